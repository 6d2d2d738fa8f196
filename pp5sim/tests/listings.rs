//! The listing format: text round-trips through parse and print, and malformed text gets an
//! error with its line and column.

mod common;

use common::{listing, Rng};
use pp5sim::isa::{parse, Listing};

#[test]
fn corpus_prints_back_unchanged() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/listings");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("the corpus folder") {
        let path = entry.expect("readable").path();
        let text = std::fs::read_to_string(&path).expect("utf-8");
        let parsed = parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(parsed.to_string(), text, "{}", path.display());
        n += 1;
    }
    assert!(n >= 3);
}

#[test]
fn random_listings_round_trip() {
    for seed in 0..500 {
        let mut rng = Rng(seed);
        let l: Listing = listing(&mut rng, 60, 208);
        let text = l.to_string();
        assert_eq!(parse(&text), Ok(l), "seed {seed}:\n{text}");
    }
}

#[test]
fn malformed_listings_are_errors_with_positions() {
    let cases = [
        ("    add m1, m2\n", "1:15: expected `,`"),
        ("    frob m1\n", "1:5: unknown instruction `frob`"),
        ("    copy m208, m1\n", "1:10: memory bit 208 is out of range (0 to 207)"),
        ("    copy E, x7\n", "1:13: `x7` is not an operand (m0-m207, E, q0-q63, 0 or 1)"),
        ("    copy 5, m1\n", "1:10: `5` is not a destination (m0-m207, E or _)"),
        ("    alu.9.e8 m1, m2, m3\n", "1:9: `9` is not a two-digit hex truth table"),
        ("    store b128, m0\n", "1:11: backing-store block 128 is out of range (0 to 127)"),
        ("    load m177, b0\n", "1:10: first memory bit of a block 177 is out of range (0 to 176)"),
        ("    qee 1, 2\n", "1:13: expected `,`"),
        ("    qee 1, 2, 99999999999\n", "1:15: `99999999999` is not a 32-bit integer"),
        ("    copy m1, q64\n", "1:14: evaluator bit 64 is out of range (0 to 63)"),
        ("; fine\n    add m1, m2, m3 m4\n", "2:20: unexpected text after the instruction"),
    ];
    for (text, want) in cases {
        assert_eq!(parse(text).map(|_| ()).unwrap_err().to_string(), want, "{text:?}");
    }
}

#[test]
fn random_text_never_panics() {
    let words = [
        "add",
        "m1",
        ",",
        "E",
        "q3",
        "qee",
        "store",
        "load",
        "b1",
        "alu.96.e8",
        "_",
        ";",
        "\n",
        "-5",
        "m999",
        "0",
        "1",
        "copy",
    ];
    for seed in 0..3000 {
        let mut rng = Rng(seed);
        let mut s = String::new();
        for _ in 0..rng.below(30) {
            if rng.chance(5) {
                s.push(char::from_u32(rng.below(0x3000) as u32).unwrap_or('?'));
            }
            s.push_str(words[rng.below(words.len() as u64) as usize]);
            s.push(' ');
        }
        let _ = parse(&s);
    }
}
