//! Prints the key reference table of the README: `cargo run -p taskc-lang --example reference`.
fn main() {
    print!("{}", taskc_lang::schema::reference_markdown());
}
