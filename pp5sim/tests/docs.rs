//! docs/pp5.md holds the routine cost table exactly as `pp5sim costs` generates it.

#[test]
fn cost_table_in_the_docs_is_current() {
    let doc =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/pp5.md"))
            .expect("docs/pp5.md");
    let table = pp5sim::routines::cost_table();
    assert!(
        doc.contains(&table),
        "docs/pp5.md is out of date: paste the output of `cargo run -p pp5sim -- costs`:\n{table}"
    );
}
