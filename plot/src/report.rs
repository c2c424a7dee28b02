//! The report: one self-contained HTML page (inline SVG, no external resource, no script)
//! with the task's summary, any tables given, and every figure.

use crate::Figure;

/// A preformatted section of the report: a heading and its text.
pub struct Section {
    pub heading: String,
    pub text: String,
}

/// The page for task `task`: the sections in order, then the figures, each under its title.
pub fn html(task: &str, sections: &[Section], figures: &[Figure]) -> String {
    let mut page = String::new();
    page.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    page.push_str(&format!("<title>taskc report: {}</title>\n", escape(task)));
    page.push_str(
        "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#111}\
         pre{background:#f4f4f4;padding:1em;overflow-x:auto;font-size:13px}\
         figure{margin:2em 0}svg{max-width:100%;height:auto}figcaption{font-weight:bold;margin-bottom:.5em}</style>\n",
    );
    page.push_str("</head>\n<body>\n");
    page.push_str(&format!("<h1>Task <code>{}</code></h1>\n", escape(task)));
    for section in sections {
        page.push_str(&format!(
            "<h2>{}</h2>\n<pre>{}</pre>\n",
            escape(&section.heading),
            escape(&section.text)
        ));
    }
    if !figures.is_empty() {
        page.push_str("<h2>Figures</h2>\n");
    }
    for figure in figures {
        page.push_str(&format!(
            "<figure id=\"{}\">\n<figcaption>{}</figcaption>\n{}\n</figure>\n",
            figure.kind.name(),
            escape(figure.kind.title()),
            inline(&figure.svg)
        ));
    }
    page.push_str("</body>\n</html>\n");
    page
}

/// An SVG document as an element of an HTML page: without its XML declaration.
fn inline(svg: &str) -> &str {
    let svg = svg.trim_start();
    match svg.strip_prefix("<?xml") {
        Some(rest) => rest
            .find("?>")
            .map_or(svg, |end| rest[end + 2..].trim_start()),
        None => svg,
    }
}

/// Text as HTML: `&`, `<`, `>` and `"` escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::Kind;

    #[test]
    fn the_page_escapes_text_and_inlines_figures_without_their_declaration() {
        let figure = Figure {
            kind: Kind::Table,
            svg: "<?xml version=\"1.0\"?>\n<svg width=\"1\"></svg>".to_string(),
        };
        let sections = [Section {
            heading: "a < b".to_string(),
            text: "x & y".to_string(),
        }];
        let page = html("t", &sections, &[figure]);
        assert!(page.contains("<h2>a &lt; b</h2>"));
        assert!(page.contains("<pre>x &amp; y</pre>"));
        assert!(page.contains("<figure id=\"table\">"));
        assert!(page.contains("<svg width=\"1\"></svg>"));
        assert!(!page.contains("<?xml"));
        assert!(!page.contains("<script"));
    }
}
