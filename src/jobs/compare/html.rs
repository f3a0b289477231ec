//! index.html for `horde compare all`: every experiment's image (and difference image) with a
//! caption on what to look at. Plain HTML, relative links, no scripts.

use super::Experiment;

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

pub fn index(exps: &[Experiment]) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>horde compare</title>\n\
         <style>body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;background:#f4f4f4;color:#222}\
         img{max-width:100%;border:1px solid #999;margin:0.5em 0}section{margin-bottom:3em}\
         li{margin:0.2em 0}</style>\n</head>\n<body>\n<h1>horde compare</h1>\n<p>Each image shows variants \
         of one scene rendered by horde (same camera, same pose), with the figures measured on this run \
         under each cell. Difference images are |A &minus; B| amplified four times: black where the \
         variants agree.</p>\n<ul>\n",
    );
    for x in exps {
        h += &format!("<li><a href=\"#{0}\">{0}</a></li>\n", escape(x.name));
    }
    h += "</ul>\n";
    for x in exps {
        let n = escape(x.name);
        h += &format!("<section id=\"{n}\">\n<h2>{n}</h2>\n");
        for para in x.caption.split("\n\n") {
            h += &format!("<p>{}</p>\n", escape(para.trim()));
        }
        h += &format!("<p><a href=\"{n}.png\"><img src=\"{n}.png\" alt=\"{n}\"></a></p>\n");
        if x.diff.is_some() {
            h += &format!("<p><a href=\"{n}-diff.png\"><img src=\"{n}-diff.png\" alt=\"{n} difference\"></a></p>\n");
        }
        h += "<ul>\n";
        for v in &x.variants {
            h += &format!("<li><b>{}</b>: {}</li>\n", escape(&v.label), escape(&v.figures));
        }
        h += "</ul>\n</section>\n";
    }
    h += "</body>\n</html>\n";
    h
}
