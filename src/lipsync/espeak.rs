//! espeak-ng through its C library, loaded at run time (dlopen of `libespeak-ng.so.1`), so
//! horde builds and runs without it and says what to install when `--text` needs it.
//!
//! One synthesis gives both the audio and the timing: espeak-ng is initialised in
//! synchronous mode with phoneme events on (`espeakINITIALIZE_PHONEME_EVENTS`), and the
//! callback given to `espeak_SetSynthCallback` receives each block of 16-bit samples together
//! with the events in it; an `espeakEVENT_PHONEME` event carries the phoneme's mnemonic and
//! the sample where it starts. A phoneme ends where the next starts; the last at the end of
//! the audio.
//!
//! This file is the one place outside `src/gpu/` with `unsafe`: calling a C library has no
//! safe form. Every block says why it is sound; the layout of `espeak_EVENT` is checked at
//! compile time against `/usr/include/espeak-ng/speak_lib.h` (API revision 12) for 64-bit
//! targets.

use super::{err, LipsyncError, Phoneme, Result};
use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_short, c_uint, c_void, CString};
use std::sync::{Mutex, OnceLock};

/// Where the library is looked for, in order (the dynamic loader's search path), unless
/// `HORDE_ESPEAK_LIB` names a file.
pub const LIBRARY_NAMES: [&str; 3] = ["libespeak-ng.so.1", "libespeak-ng.so", "libespeak-ng.1.dylib"];

/// The install hint every "not found" error carries.
pub const INSTALL_HINT: &str = "espeak-ng not found: install espeak-ng (apt-get install espeak-ng libespeak-ng-dev)";

/// `espeak_EVENT` of speak_lib.h: 6 ints, a pointer, then a union of int, pointer and
/// `char[8]`, which is read here only as its 8 bytes (the phoneme name).
#[repr(C)]
struct EspeakEvent {
    kind: c_int,
    unique_identifier: c_uint,
    text_position: c_int,
    length: c_int,
    audio_position: c_int,
    sample: c_int,
    user_data: *mut c_void,
    id: EventId,
}

/// The event's `id` union: as large as `char[8]`, aligned as its pointer member.
#[repr(C)]
struct EventId {
    string: [u8; 8],
    _align: [*const c_char; 0],
}

#[cfg(target_pointer_width = "64")]
const _: () = {
    assert!(std::mem::size_of::<EspeakEvent>() == 40);
    assert!(std::mem::offset_of!(EspeakEvent, audio_position) == 16);
    assert!(std::mem::offset_of!(EspeakEvent, sample) == 20);
    assert!(std::mem::offset_of!(EspeakEvent, user_data) == 24);
    assert!(std::mem::offset_of!(EspeakEvent, id) == 32);
};

const EVENT_LIST_TERMINATED: c_int = 0;
const EVENT_PHONEME: c_int = 7;
const AUDIO_OUTPUT_SYNCHRONOUS: c_int = 2;
const INITIALIZE_PHONEME_EVENTS: c_int = 0x0001;
const INITIALIZE_DONT_EXIT: c_int = 0x8000;
const POS_CHARACTER: c_int = 1;
const CHARS_UTF8: c_uint = 1;
const PARAM_RATE: c_int = 1;

type SynthCallback = unsafe extern "C" fn(*mut c_short, c_int, *mut EspeakEvent) -> c_int;
type FnInitialize = unsafe extern "C" fn(c_int, c_int, *const c_char, c_int) -> c_int;
type FnSetSynthCallback = unsafe extern "C" fn(Option<SynthCallback>);
type FnSetVoiceByName = unsafe extern "C" fn(*const c_char) -> c_int;
type FnSetParameter = unsafe extern "C" fn(c_int, c_int, c_int) -> c_int;
type FnSynth =
    unsafe extern "C" fn(*const c_void, usize, c_uint, c_int, c_uint, c_uint, *mut c_uint, *mut c_void) -> c_int;
type FnSynchronize = unsafe extern "C" fn() -> c_int;

/// The loaded, initialised library. espeak-ng keeps global state, so one synthesis runs at
/// a time (the mutex around it).
struct Engine {
    _lib: libloading::Library,
    rate: u32,
    set_voice: FnSetVoiceByName,
    set_parameter: FnSetParameter,
    synth: FnSynth,
    synchronize: FnSynchronize,
}

/// What one synthesis gave: the audio and the phonemes timed in it.
#[derive(Clone, Debug)]
pub struct Synthesis {
    pub rate: u32,
    pub samples: Vec<i16>,
    /// espeak-ng mnemonics ("h", "@", "oU", "_:", ...), ascending, covering the audio.
    pub phonemes: Vec<Phoneme>,
}

impl Synthesis {
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / self.rate as f64
    }
}

/// Samples and (mnemonic, start sample, start ms) of the synthesis in progress on this thread: the
/// callback runs on the thread that called `espeak_Synth` in synchronous mode.
#[derive(Default)]
struct Collected {
    samples: Vec<i16>,
    phonemes: Vec<(String, i64, i64)>,
}

thread_local! {
    static COLLECTED: RefCell<Option<Collected>> = const { RefCell::new(None) };
}

unsafe extern "C" fn on_synth(wav: *mut c_short, numsamples: c_int, events: *mut EspeakEvent) -> c_int {
    COLLECTED.with(|c| {
        let Ok(mut guard) = c.try_borrow_mut() else { return 1 };
        let Some(col) = guard.as_mut() else { return 1 };
        if !wav.is_null() && numsamples > 0 {
            // Safety: espeak-ng passes `numsamples` valid 16-bit samples at `wav` for the
            // duration of this call (speak_lib.h, t_espeak_callback); we copy them out.
            let block = unsafe { std::slice::from_raw_parts(wav, numsamples as usize) };
            col.samples.extend_from_slice(block);
        }
        if events.is_null() {
            return 0;
        }
        let mut i = 0usize;
        loop {
            // Safety: `events` is an array terminated by an event of type
            // espeakEVENT_LIST_TERMINATED, valid during this call; we stop at the terminator
            // and read only plain-data fields (the layout is asserted above).
            let ev = unsafe { &*events.add(i) };
            if ev.kind == EVENT_LIST_TERMINATED {
                break;
            }
            if ev.kind == EVENT_PHONEME {
                let bytes = &ev.id.string;
                let len = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
                let name = String::from_utf8_lossy(&bytes[..len]).into_owned();
                col.phonemes.push((name, ev.sample as i64, ev.audio_position as i64));
            }
            i += 1;
        }
        0
    })
}

fn load() -> std::result::Result<Engine, String> {
    let names: Vec<String> = match std::env::var("HORDE_ESPEAK_LIB") {
        Ok(p) if !p.is_empty() => vec![p],
        _ => LIBRARY_NAMES.iter().map(|s| s.to_string()).collect(),
    };
    let mut last = String::new();
    let mut lib = None;
    for n in &names {
        // Safety: loading runs the library's initialisers; libespeak-ng's only set up its
        // own static state. No other code in horde loads it, so nothing races its init.
        match unsafe { libloading::Library::new(n) } {
            Ok(l) => {
                lib = Some(l);
                break;
            }
            Err(e) => last = e.to_string(),
        }
    }
    let Some(lib) = lib else {
        return Err(format!("{INSTALL_HINT}; looked for {} on the dynamic loader's path ({last})", names.join(", ")));
    };
    // Safety: each symbol is declared with the C signature speak_lib.h (revision 12) gives
    // it; the function pointers are used only while `lib`, kept in the Engine, is loaded.
    let (init, set_cb, set_voice, set_parameter, synth, synchronize) = unsafe {
        let sym = |name: &[u8]| -> std::result::Result<*const c_void, String> {
            lib.get::<*const c_void>(name).map(|s| *s).map_err(|e| format!("espeak-ng library: {e}"))
        };
        (
            std::mem::transmute::<*const c_void, FnInitialize>(sym(b"espeak_Initialize\0")?),
            std::mem::transmute::<*const c_void, FnSetSynthCallback>(sym(b"espeak_SetSynthCallback\0")?),
            std::mem::transmute::<*const c_void, FnSetVoiceByName>(sym(b"espeak_SetVoiceByName\0")?),
            std::mem::transmute::<*const c_void, FnSetParameter>(sym(b"espeak_SetParameter\0")?),
            std::mem::transmute::<*const c_void, FnSynth>(sym(b"espeak_Synth\0")?),
            std::mem::transmute::<*const c_void, FnSynchronize>(sym(b"espeak_Synchronize\0")?),
        )
    };
    // Safety: called once per process (this runs inside a OnceLock), before any synthesis;
    // a null path means espeak-ng's default data folder, and DONT_EXIT makes a missing data
    // folder an error return instead of exit(). The callback is a plain `extern "C"` fn.
    let rate = unsafe {
        let rate =
            init(AUDIO_OUTPUT_SYNCHRONOUS, 0, std::ptr::null(), INITIALIZE_PHONEME_EVENTS | INITIALIZE_DONT_EXIT);
        if rate > 0 {
            set_cb(Some(on_synth));
        }
        rate
    };
    if rate <= 0 {
        return Err(
            "espeak-ng: espeak_Initialize failed (is espeak-ng-data installed? apt-get install espeak-ng)".into()
        );
    }
    Ok(Engine { _lib: lib, rate: rate as u32, set_voice, set_parameter, synth, synchronize })
}

fn engine() -> Result<&'static Mutex<Engine>> {
    static ENGINE: OnceLock<std::result::Result<Mutex<Engine>, String>> = OnceLock::new();
    ENGINE.get_or_init(|| load().map(Mutex::new)).as_ref().map_err(|e| LipsyncError(e.clone()))
}

/// Whether the library loads (and where it was looked for, if not).
pub fn available() -> Result<()> {
    engine().map(|_| ())
}

/// Speak `text` with `voice` (an espeak-ng voice name, e.g. "en", "en-us") at `wpm` words a
/// minute (espeak-ng's default 175 when None): the audio and its timed phonemes.
pub fn synthesize(text: &str, voice: &str, wpm: Option<u32>) -> Result<Synthesis> {
    if text.trim().is_empty() {
        return err("--text: empty; give the words to speak");
    }
    let c_text = CString::new(text).map_err(|_| LipsyncError("--text: contains a NUL character".into()))?;
    let c_voice = CString::new(voice).map_err(|_| LipsyncError("--voice: contains a NUL character".into()))?;
    if let Some(w) = wpm {
        if !(80..=450).contains(&w) {
            return err(format!("--rate {w}: espeak-ng speaks 80 to 450 words a minute"));
        }
    }
    let engine = engine()?.lock().unwrap_or_else(|p| p.into_inner());
    COLLECTED.with(|c| *c.borrow_mut() = Some(Collected::default()));
    let bytes = c_text.as_bytes_with_nul();
    // Safety: the strings are NUL-terminated and outlive the calls; in synchronous mode
    // espeak_Synth returns when synthesis is done, the callback having run on this thread,
    // and the engine mutex keeps any other thread out of espeak-ng's global state meanwhile.
    let (voice_rc, synth_rc) = unsafe {
        let voice_rc = (engine.set_voice)(c_voice.as_ptr());
        let mut synth_rc = -1;
        if voice_rc == 0 {
            (engine.set_parameter)(PARAM_RATE, wpm.unwrap_or(175) as c_int, 0);
            synth_rc = (engine.synth)(
                bytes.as_ptr().cast(),
                bytes.len(),
                0,
                POS_CHARACTER,
                0,
                CHARS_UTF8,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
            );
            (engine.synchronize)();
        }
        (voice_rc, synth_rc)
    };
    let rate = engine.rate;
    let col = COLLECTED.with(|c| c.borrow_mut().take()).unwrap_or_default();
    if voice_rc != 0 {
        return err(format!("--voice '{voice}': espeak-ng has no such voice (espeak-ng --voices lists them)"));
    }
    if synth_rc != 0 {
        return err(format!("espeak-ng: espeak_Synth failed (error {synth_rc})"));
    }
    if col.samples.is_empty() {
        return err("espeak-ng: synthesis produced no audio");
    }
    let total = col.samples.len() as i64;
    // `sample` is the start in samples; `audio_position` (ms) is the same position truncated
    // (measured: 264 samples -> 11 ms at 22,050 Hz), the fallback should a build report none.
    let mut marks: Vec<(String, i64)> = col
        .phonemes
        .into_iter()
        .map(|(name, sample, ms)| {
            let at = if sample > 0 || ms == 0 { sample } else { ms * rate as i64 / 1000 };
            (name, at)
        })
        .collect();
    marks.sort_by_key(|m| m.1);
    let phonemes = marks
        .iter()
        .enumerate()
        .map(|(i, (name, at))| {
            let end = marks.get(i + 1).map_or(total, |n| n.1).min(total);
            let at = (*at).min(total);
            Phoneme { name: name.clone(), start: at as f64 / rate as f64, end: end as f64 / rate as f64, line: 0 }
        })
        .collect();
    Ok(Synthesis { rate, samples: col.samples, phonemes })
}
