//! The text form round-trips: parse(print(p)) == p for generated programs, and
//! print(parse(t)) == t for the text that print wrote.

use tcir::random::{self, Rng, Shape};
use tcir::{text, verify};

#[test]
fn generated_programs_round_trip() {
    for seed in 0..2000 {
        let mut rng = Rng::new(seed);
        let shape = Shape { insts: 1 + (seed as usize % 40), ..Shape::default() };
        let p = random::program(&mut rng, shape);
        verify::verify(&p).unwrap_or_else(|e| panic!("seed {seed}: {e:?}\n{p}"));
        let t = text::print(&p);
        let q = text::parse(&t).unwrap_or_else(|e| panic!("seed {seed}: {e}\n{t}"));
        assert_eq!(*p, q, "seed {seed}");
        assert_eq!(text::print(&q), t);
    }
}

#[test]
fn malformed_texts_are_errors_with_positions() {
    let cases = [
        ("", "1:1: empty text: expected `program NAME`"),
        ("program p\n", "2:1: missing `end`"),
        ("prog p\nend\n", "1:1: a program starts with `program NAME`"),
        (
            "program p\n    v1: s15.16 = const 0.0\nend\n",
            "2:5: expected `v0` (values are numbered in order), found `v1`",
        ),
        (
            "program p\n    v0: s99.16 = const 0.0\nend\n",
            "2:9: a fixed-point type has at most 32 bits, `s99.16` has 116",
        ),
        ("program p\n    v0: s15.16 = const 0.1\nend\n", "2:24: `0.1` has no exact value in s15.16"),
        ("program p\n    v0: s15.16 = add v0, v0\nend\n", "2:22: v0 is not defined before this line"),
        ("program p\n    v0: s15.16 = frob\nend\n", "2:18: unknown operation `frob`"),
        ("program p\n    v0: s15.16 = input X\nend\n", "2:24: input `X` is not declared"),
        ("program p\nend\nmore\n", "3:1: text after `end`"),
        ("program p\n    v0: bool = const maybe\nend\n", "2:22: a bool constant is `true` or `false`"),
    ];
    for (src, want) in cases {
        let got = text::parse(src).map(|_| ()).unwrap_err().to_string();
        assert_eq!(got, want, "for {src:?}");
    }
}

#[test]
fn random_text_never_panics() {
    let words = [
        "program",
        "p",
        "v0",
        ":",
        "s15.16",
        "=",
        "add",
        "v1",
        ",",
        "input",
        "end",
        "\n",
        "const",
        "1.5",
        "output",
        "bool",
        "param",
        "select",
        "shl",
        "99999999999999",
    ];
    for seed in 0..3000 {
        let mut rng = Rng::new(seed);
        let mut s = String::new();
        for _ in 0..rng.below(40) {
            if rng.chance(10) {
                s.push(char::from_u32(rng.below(0x250) as u32).unwrap_or('?'));
            } else {
                s.push_str(words[rng.below(words.len() as u64) as usize]);
                s.push(' ');
            }
        }
        let _ = text::parse(&s).map(|p| verify::verify(&p));
    }
}
