//! Lip-sync tests without espeak-ng: phoneme files, the viseme table, coarticulation, the
//! map, WAV and the amplitude fallback. (espeak-ng end to end is in tests/lipsync.rs.)

use super::phonemes::{parse_moho, parse_timing};
use super::*;

const MOON_PIE: &str = include_str!("../../tests/data/lipsync/moon_pie.txt");
const HELLO_DAT: &str = include_str!("../../tests/data/lipsync/hello.dat");

fn keys_of(text: &str) -> Vec<VisemeKey> {
    let f = parse_timing(text, "moon_pie.txt").unwrap();
    VisemeTable::builtin().keys(&f.phonemes, f.alphabet, f.duration, "moon_pie.txt").unwrap()
}

fn approx(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

/// (viseme, start, end, phonemes) of each key.
fn summary(keys: &[VisemeKey]) -> Vec<(&'static str, f64, f64, String)> {
    keys.iter().map(|k| (k.viseme.name(), k.start, k.end, k.phonemes.clone())).collect()
}

fn assert_keys(got: &[VisemeKey], want: &[(&str, f64, f64, &str)]) {
    let g = summary(got);
    assert_eq!(g.len(), want.len(), "keys: {g:?}");
    for (g, w) in g.iter().zip(want) {
        assert!(g.0 == w.0 && approx(g.1, w.1) && approx(g.2, w.2) && g.3 == w.3, "got {g:?}, want {w:?}");
    }
}

#[test]
fn timing_file_gives_the_expected_viseme_keys() {
    // By hand from tests/data/lipsync/moon_pie.txt and data/lipsync/visemes.toml [arpabet]:
    // 0-0.10 is before the first phoneme: sil. M -> PP. UW1 (stress digit dropped: UW) -> ou.
    // N -> nn. 0.55-0.60 is a gap: sil. P -> PP. AY1 -> aa. T -> DD. IH1 -> ih. D and T both
    // DD and touching: one key 1.20-1.40 "D T". UW1 -> ou. SIL -> sil.
    assert_keys(
        &keys_of(MOON_PIE),
        &[
            ("sil", 0.0, 0.10, ""),
            ("PP", 0.10, 0.20, "M"),
            ("ou", 0.20, 0.45, "UW1"),
            ("nn", 0.45, 0.55, "N"),
            ("sil", 0.55, 0.60, ""),
            ("PP", 0.60, 0.70, "P"),
            ("aa", 0.70, 0.95, "AY1"),
            ("DD", 0.95, 1.05, "T"),
            ("ih", 1.05, 1.20, "IH1"),
            ("DD", 1.20, 1.40, "D T"),
            ("ou", 1.40, 1.60, "UW1"),
            ("sil", 1.60, 1.70, "SIL"),
        ],
    );
}

#[test]
fn papagayo_switch_file_parses() {
    // hello.dat (CRLF, as Papagayo on Windows writes) at 24 fps: frames are 1-based, so
    // frame F starts at (F - 1) / 24; each switch holds until the next; the last (16 rest)
    // holds one frame, so the clip ends at 16 / 24.
    let f = parse_moho(HELLO_DAT, "hello.dat", 24.0).unwrap();
    assert_eq!(f.alphabet, Alphabet::Blair);
    let names: Vec<&str> = f.phonemes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["rest", "E", "L", "O", "rest"]);
    let bounds: Vec<(f64, f64)> = f.phonemes.iter().map(|p| (p.start * 24.0, p.end * 24.0)).collect();
    for (g, w) in bounds.iter().zip([(0.0, 4.0), (4.0, 7.0), (7.0, 9.0), (9.0, 15.0), (15.0, 16.0)]) {
        assert!(approx(g.0, w.0) && approx(g.1, w.1), "frames {bounds:?}");
    }
    assert!(approx(f.duration, 16.0 / 24.0));
    assert_eq!(f.phonemes[1].line, 3, "lines count the header as line 1");
    let keys = VisemeTable::builtin().keys(&f.phonemes, f.alphabet, f.duration, "hello.dat").unwrap();
    // Preston Blair: rest -> sil, E -> E, L -> nn, O -> oh.
    assert_keys(
        &keys,
        &[
            ("sil", 0.0, 4.0 / 24.0, "rest"),
            ("E", 4.0 / 24.0, 7.0 / 24.0, "E"),
            ("nn", 7.0 / 24.0, 9.0 / 24.0, "L"),
            ("oh", 9.0 / 24.0, 15.0 / 24.0, "O"),
            ("sil", 15.0 / 24.0, 16.0 / 24.0, "rest"),
        ],
    );
    // At 30 fps the same frames are other times.
    let f30 = parse_moho(HELLO_DAT, "hello.dat", 30.0).unwrap();
    assert!(approx(f30.phonemes[1].start, 4.0 / 30.0));
}

#[test]
fn bad_files_give_one_line_errors_with_file_and_line() {
    let cases: [(&str, &str); 6] = [
        ("0.0 0.1 AA\n0.2 0.1 B\n", "t.txt:2: end 0.1 is not after start 0.2"),
        ("0.0 0.3 AA\n0.2 0.4 B\n", "t.txt:2: starts at 0.2, before the previous phoneme ends (0.3, line 1)"),
        ("# only a comment\n", "t.txt: no phonemes"),
        ("0.0 x AA\n", "t.txt:1: end 'x' is not a time"),
        ("0.0 0.1 AA\nalphabet espeak\n", "t.txt:2: 'alphabet' must come once, before the first phoneme"),
        ("alphabet klingon\n", "t.txt:1: unknown alphabet 'klingon'"),
    ];
    for (text, want) in cases {
        let e = parse_timing(text, "t.txt").unwrap_err().0;
        assert!(e.starts_with(want), "{text:?}: got '{e}', want '{want}...'");
        assert!(!e.contains('\n'));
    }
    let e = parse_timing("0.0 0.1 QQ\n", "t.txt").unwrap();
    let e = VisemeTable::builtin().keys(&e.phonemes, e.alphabet, e.duration, "t.txt").unwrap_err().0;
    assert_eq!(e, "t.txt:1: phoneme 'QQ' is not in the arpabet table (data/lipsync/visemes.toml)");
    let moho: [(&str, &str); 4] = [
        ("1 rest\n", "m.dat:1: expected the header 'MohoSwitch1', got '1 rest'"),
        ("MohoSwitch1\n0 rest\n", "m.dat:2: frame 0: Moho frames count from 1"),
        ("MohoSwitch1\n5 E\n3 O\n", "m.dat:3: frame 3 comes before the previous switch's frame 5 (line 2)"),
        ("MohoSwitch1\n", "m.dat: no switches after the header"),
    ];
    for (text, want) in moho {
        let e = parse_moho(text, "m.dat", 24.0).unwrap_err().0;
        assert!(e.starts_with(want), "{text:?}: got '{e}', want '{want}...'");
    }
}

#[test]
fn lookup_rules() {
    let t = VisemeTable::builtin();
    let v = |n: &str, a| match t.lookup(n, a) {
        Some(visemes::Shows::Viseme(v)) => v.name(),
        Some(visemes::Shows::Prev) => "prev",
        None => "none",
    };
    // espeak-ng: longest prefix in the table; "_..." is a pause.
    assert_eq!(v("@2", Alphabet::Espeak), "E");
    assert_eq!(v("t#", Alphabet::Espeak), "DD");
    assert_eq!(v("aI3", Alphabet::Espeak), "aa");
    assert_eq!(v("@L", Alphabet::Espeak), "nn", "@L is in the table itself, not cut to @");
    assert_eq!(v("_:", Alphabet::Espeak), "sil");
    assert_eq!(v(";", Alphabet::Espeak), "prev");
    // espeak-ng's D is th; ARPAbet's D is d: the alphabets are kept apart.
    assert_eq!(v("D", Alphabet::Espeak), "TH");
    assert_eq!(v("D", Alphabet::Arpabet), "DD");
    assert_eq!(v("ah0", Alphabet::Arpabet), "aa");
    assert_eq!(v("mbp", Alphabet::Blair), "PP");
    assert_eq!(v("WQ", Alphabet::Blair), "ou");
    assert_eq!(v("kk", Alphabet::Viseme), "kk");
    assert_eq!(v("Q", Alphabet::Espeak), "none");
}

#[test]
fn every_shipped_espeak_english_phoneme_has_a_viseme() {
    // The mnemonics espeak-ng 1.51 reported for the GPL-3 text under en, en-us, en-gb-x-rp,
    // en-029 and en-gb-scotland (collected once through its phoneme events), plus x.
    let seen = "0 3 3: ; ? @ @- @2 @5 @L A: A@ D E I I# I2 IR N O2 O: O@ OI S T U U@ V VR Z _ _! _: a a# \
                aI aI2 aI3 aI@ aU aa b d dZ e@ eI f g h i i: i@ i@3 j k l m n n- o@ oU p r r- s t t# t2 \
                tS t[ u: v w w# x z";
    // And those of the fr, es, de and it voices on a few sentences of each.
    let other = "(es) (it) * ** A~ B C E: E~ O~ W W~ _| e e: l^ n^ o o: oI ss ts u w2 y y- z2";
    let t = VisemeTable::builtin();
    for p in seen.split_whitespace().chain(other.split_whitespace()) {
        assert!(t.lookup(p, Alphabet::Espeak).is_some(), "espeak-ng phoneme '{p}' has no viseme");
    }
}

#[test]
fn bilabial_closure_reaches_zero() {
    let keys = keys_of(MOON_PIE);
    let c = Coarticulation::builtin();
    let clip = c.clip(&keys, 1.7, 30.0);
    let jaw = unit_index("jaw_drop").unwrap();
    let part = unit_index("lips_part").unwrap();
    // P is 0.60-0.70, its core the middle half 0.625-0.675; aa (jaw 0.8) follows at 0.70 with
    // a 0.06 s attack, so without closure its influence at 0.65 would open the jaw.
    for t in [0.625, 0.65, 0.675] {
        let w = c.weights_at(&keys, t);
        for &u in &c.closure_zero {
            assert_eq!(w[u], 0.0, "{} at {t}", UNITS[u]);
        }
    }
    // The clip has keys at the core's edges, so a renderer interpolating it closes the lips.
    for edge in [0.625, 0.675, 0.125, 0.175] {
        let k = clip.times.iter().position(|&t| (t - edge).abs() < 1e-6).expect("a key at the closure's edge");
        assert_eq!(clip.weights[k][jaw], 0.0);
        assert_eq!(clip.weights[k][part], 0.0);
    }
    // The same without closure: the jaw is open there, so the assertion above can fail.
    let open = Coarticulation { closure: Vec::new(), ..c.clone() };
    assert!(open.weights_at(&keys, 0.65)[jaw] > 0.05, "{}", open.weights_at(&keys, 0.65)[jaw]);
    // And outside the core it opens again: at the middle of aa the jaw is well open.
    assert!(c.weights_at(&keys, 0.82)[jaw] > 0.5);
}

#[test]
fn rounding_starts_before_the_vowel() {
    let keys = keys_of(MOON_PIE);
    let c = Coarticulation::builtin();
    let pucker = unit_index("lip_pucker").unwrap();
    // The second UW starts at 1.40 after DD (1.20-1.40), which has no pucker, and ih, whose
    // release ends at 1.28. The ordinary attack (0.06 s) starts at 1.34; anticipation (0.15 s)
    // at 1.25. At 1.30 the envelope is (1.30 - 1.25) / 0.15 = 1/3 of ou's 0.8 pucker.
    let w = c.weights_at(&keys, 1.30)[pucker];
    assert!((w - 0.8 / 3.0).abs() < 1e-5, "pucker at 1.30: {w}");
    // Still nothing before the anticipation window.
    assert_eq!(c.weights_at(&keys, 1.24)[pucker], 0.0);
    // Without anticipation (lead = attack) nothing has rounded by 1.30: the test can fail.
    let late = Coarticulation { anticipate: 0.0, ..c.clone() };
    assert_eq!(late.weights_at(&keys, 1.30)[pucker], 0.0);
    // In the clip, the first key with pucker rising toward that vowel is before the vowel's
    // ordinary attack would begin.
    let clip = c.clip(&keys, 1.7, 30.0);
    let first = clip.times.iter().zip(&clip.weights).find(|(&t, row)| t > 1.2 && row[pucker] > 0.0).unwrap();
    assert!(*first.0 < 1.40 - c.attack, "rounding first at {}", first.0);
}

#[test]
fn neighbours_overlap() {
    let keys = keys_of(MOON_PIE);
    let c = Coarticulation::builtin();
    let jaw = unit_index("jaw_drop").unwrap();
    // At the middle of ih (1.05-1.20) the neighbours' attack/release windows are past, so ih's
    // own target (jaw 0.2).
    assert!((c.weights_at(&keys, 1.125)[jaw] - 0.2).abs() < 1e-6);
    // At 0.97, inside DD (jaw 0.2), aa (jaw 0.8) is still releasing: (0.97 - 0.95) / 0.08 gone,
    // influence 0.75; the weighted average is (1 * 0.2 + 0.75 * 0.8) / 1.75.
    let w = c.weights_at(&keys, 0.97)[jaw];
    assert!((w - (0.2 + 0.75 * 0.8) / 1.75).abs() < 1e-5, "{w}");
}

#[test]
fn clip_keys_and_duration() {
    let keys = keys_of(MOON_PIE);
    let clip = Coarticulation::builtin().clip(&keys, 1.7, 30.0);
    assert_eq!(*clip.times.first().unwrap(), 0.0);
    assert!(approx(*clip.times.last().unwrap(), 1.7));
    assert!(clip.times.windows(2).all(|w| w[1] > w[0]));
    // 0..=51 frames (51/30 = 1.7 exactly is the end) plus two edges for each of the two PPs.
    assert_eq!(clip.times.len(), 52 + 4);
    assert!(clip.weights.iter().flatten().all(|w| (0.0..=1.0).contains(w)));
    let json: serde_json::Value = serde_json::from_slice(&clip.to_json()).unwrap();
    assert_eq!(json["format"], clip::FORMAT);
    assert_eq!(json["names"].as_array().unwrap().len(), UNITS.len());
    assert_eq!(json["weights"].as_array().unwrap().len(), clip.times.len());
    assert_eq!(json["visemes"][1]["viseme"], "PP");
}

#[test]
fn unit_map_renames_and_sums() {
    let keys = keys_of(MOON_PIE);
    let clip = Coarticulation::builtin().clip(&keys, 1.7, 30.0);
    let m = UnitMap::parse(
        "[targets]\njaw_drop = \"jawOpen\"\nlip_corner_puller_left = \"smile\"\nlip_corner_puller_right = \"smile\"\n",
        "map.toml",
    )
    .unwrap();
    let out = m.apply(&clip);
    assert_eq!(out.names, ["smile", "jawOpen"], "targets in the order of their first unit");
    for k in 0..clip.times.len() {
        let l = clip.weight("lip_corner_puller_left", k).unwrap();
        let r = clip.weight("lip_corner_puller_right", k).unwrap();
        assert_eq!(out.weight("smile", k).unwrap(), (l + r).min(1.0));
        assert_eq!(out.weight("jawOpen", k), clip.weight("jaw_drop", k));
    }
    let e = UnitMap::parse("[targets]\njaw = \"x\"\n", "map.toml").unwrap_err().0;
    assert!(e.starts_with("map.toml: [targets] 'jaw' is not a face unit"), "{e}");
}

#[test]
fn wav_round_trip_and_amplitude_fallback() {
    // 0.3 s silence, 0.4 s of a 220 Hz tone at half scale, 0.3 s silence, at 16 kHz.
    let rate = 16_000u32;
    let samples: Vec<i16> = (0..rate as usize)
        .map(|i| {
            let t = i as f64 / rate as f64;
            if (0.3..0.7).contains(&t) {
                ((t * 220.0 * std::f64::consts::TAU).sin() * 16384.0) as i16
            } else {
                0
            }
        })
        .collect();
    let bytes = wav::encode_wav(&samples, rate);
    assert_eq!(bytes.len(), 44 + samples.len() * 2);
    let audio = wav::decode_wav(&bytes, "t.wav").unwrap();
    assert_eq!(audio.rate, rate);
    assert_eq!(audio.samples.len(), samples.len());
    assert!((audio.samples[rate as usize / 2] - samples[rate as usize / 2] as f32 / 32768.0).abs() < 1e-6);
    let clip = wav::amplitude_clip(&audio, 30.0);
    assert!(approx(clip.duration, 1.0));
    assert!(approx(*clip.times.last().unwrap(), 1.0));
    let jaw = unit_index("jaw_drop").unwrap();
    let at = |t: f64| clip.weights[clip.times.iter().position(|&x| (x - t).abs() < 1e-6).unwrap()][jaw];
    assert_eq!(at(0.1), 0.0, "silence: mouth shut");
    assert_eq!(at(0.9), 0.0);
    // Full loudness is 0.6 of jaw. A frame's window (1/30 s) holds 7.3 periods of the tone,
    // so window RMS values differ by a few percent against the 95th-percentile reference:
    // allow 5%.
    assert!((at(0.5) - 0.6).abs() < 0.03, "the tone's middle is full loudness: {}", at(0.5));
    assert!(clip.visemes.is_empty());
    let e = wav::decode_wav(b"RIFF\0\0\0\0WAVEjunk", "t.wav").unwrap_err().0;
    assert_eq!(e, "t.wav: no fmt chunk");
    assert!(wav::decode_wav(b"hello", "t.wav").unwrap_err().0.starts_with("t.wav: not a WAV file"));
}

#[test]
fn shipped_tables_cover_every_viseme_and_unit_names_are_the_contract() {
    let c = Coarticulation::builtin();
    // The open vowel opens the jaw more than the close one; closed visemes have no units.
    assert!(c.targets[Viseme::Aa as usize][unit_index("jaw_drop").unwrap()] > 0.5);
    assert!(c.targets[Viseme::PP as usize].iter().all(|&w| w == 0.0));
    assert!(c.targets[Viseme::Sil as usize].iter().all(|&w| w == 0.0));
    let typo = coart::BUILTIN_UNITS.replace("aa = { jaw_drop", "aa = { jaw_dropp");
    let e = Coarticulation::parse(&typo, "u.toml").unwrap_err().0;
    assert!(e.contains("'jaw_dropp' is not a face unit"), "{e}");
}

#[test]
fn clip_json_round_trips_and_samples_linearly() {
    let keys = keys_of(MOON_PIE);
    let clip = Coarticulation::builtin().clip(&keys, 1.7, 30.0);
    let back = Clip::from_json(&clip.to_json(), "moon.json").unwrap();
    assert_eq!(back.names, clip.names);
    // serde_json's default float parsing may be off in the last bit of an f64.
    assert_eq!(back.times.len(), clip.times.len());
    assert!(back.times.iter().zip(&clip.times).all(|(a, b)| (a - b).abs() < 1e-12));
    assert_eq!(back.weights.len(), clip.weights.len());
    for (a, b) in back.weights.iter().flatten().zip(clip.weights.iter().flatten()) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    assert_eq!(back.visemes.len(), clip.visemes.len());
    for (a, b) in back.visemes.iter().zip(&clip.visemes) {
        assert!(a.viseme == b.viseme && a.phonemes == b.phonemes && (a.start - b.start).abs() < 1e-12);
    }
    // At a key: that key's row; halfway between two keys: their mean; outside: held.
    let k = 10;
    assert_eq!(back.sample(back.times[k]), back.weights[k]);
    let mid = 0.5 * (back.times[k] + back.times[k + 1]);
    for (c, w) in back.sample(mid).iter().enumerate() {
        let want = 0.5 * (back.weights[k][c] + back.weights[k + 1][c]);
        assert!((w - want).abs() < 1e-6, "channel {c}: {w} vs {want}");
    }
    assert_eq!(back.sample(-1.0), back.weights[0]);
    assert_eq!(back.sample(99.0), *back.weights.last().unwrap());
    assert_eq!(back.viseme_at(0.65).unwrap().viseme, Viseme::PP);
}

#[test]
fn malformed_clip_json_is_a_one_line_error_naming_the_file() {
    let good: serde_json::Value =
        serde_json::from_slice(&Coarticulation::builtin().clip(&keys_of(MOON_PIE), 1.7, 30.0).to_json()).unwrap();
    let with = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = good.clone();
        f(&mut v);
        Clip::from_json(&serde_json::to_vec(&v).unwrap(), "bad.json").unwrap_err().0
    };
    let cases: Vec<(String, &str)> = vec![
        (Clip::from_json(b"{ not json", "bad.json").unwrap_err().0, "not a lip-sync clip"),
        (with(&|v| v["format"] = "horde-lipsync/9".into()), "format"),
        (with(&|v| v["names"][1] = v["names"][0].clone()), "named twice"),
        (with(&|v| v["times"][3] = 0.0.into()), "is not after"),
        (with(&|v| v["weights"].as_array_mut().unwrap().truncate(2)), "weight rows"),
        (with(&|v| v["weights"][0].as_array_mut().unwrap().truncate(2)), "values for"),
        (with(&|v| v["fps"] = 0.0.into()), "fps"),
        (with(&|v| v["visemes"][0]["viseme"] = "zz".into()), "not a viseme"),
    ];
    for (msg, needle) in cases {
        assert!(msg.starts_with("bad.json") && msg.contains(needle) && !msg.contains('\n'), "{msg}");
    }
}

#[test]
fn frame_count_includes_both_ends() {
    assert_eq!(clip::frame_count(0.0, 30.0), 1);
    assert_eq!(clip::frame_count(0.5, 12.0), 7);
    assert_eq!(clip::frame_count(0.92, 12.0), 12);
    assert_eq!(clip::frame_count(1.7, 10.0), 18);
}
