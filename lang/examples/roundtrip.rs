use taskc_lang::*;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let to = std::env::args().nth(2).unwrap_or("task".into());
    let text = std::fs::read_to_string(&path).unwrap();
    let syntax = Syntax::from_path(std::path::Path::new(&path)).unwrap();
    let parsed = parse(&text, syntax);
    for d in &parsed.diagnostics {
        eprintln!("{}", render(d, &path, &text, RenderStyle::Plain));
    }
    let target = if to == "toml" {
        Syntax::Toml
    } else {
        Syntax::Dsl
    };
    print!("{}", format(&parsed.ast, target));
}
