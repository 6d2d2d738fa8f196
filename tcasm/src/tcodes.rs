//! The built-in T-codes: their operand forms and one-line documentation. The table drives
//! operand checking, `tcasm ops`, and the language reference.

/// One accepted shape of a T-code's operands: `regs` register operands (the destination
/// first, where the T-code writes one), then `lits` literal parameters after `;`, of which
/// the last `optional` may be left out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Form {
    pub regs: usize,
    pub lits: usize,
    pub optional: usize,
    pub syntax: &'static str,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TCode {
    pub name: &'static str,
    pub forms: &'static [Form],
    pub doc: &'static str,
}

const fn f(regs: usize, lits: usize, syntax: &'static str) -> Form {
    Form { regs, lits, optional: 0, syntax }
}

macro_rules! binary {
    ($name:literal, $doc:literal) => {
        TCode {
            name: $name,
            forms: &[f(3, 0, concat!($name, " DEST, A, B")), f(2, 1, concat!($name, " DEST, A; K"))],
            doc: $doc,
        }
    };
}

macro_rules! cond {
    ($name:literal, $doc:literal) => {
        TCode {
            name: $name,
            forms: &[f(2, 0, concat!($name, " A, B")), f(1, 1, concat!($name, " A; K"))],
            doc: $doc,
        }
    };
}

pub const TCODES: &[TCode] = &[
    TCode { name: "copy", forms: &[f(2, 0, "copy DEST, SRC")], doc: "DEST := SRC" },
    TCode { name: "set", forms: &[f(1, 1, "set DEST; VALUE")], doc: "DEST := VALUE" },
    binary!("add", "DEST := A + B, saturating"),
    binary!("sub", "DEST := A - B, saturating"),
    binary!("mul", "DEST := A * B, rounded down, saturating"),
    binary!("div", "DEST := A / B, rounded down, saturating; x / 0 saturates towards x's sign"),
    binary!("min", "DEST := the smaller of A and B"),
    binary!("max", "DEST := the larger of A and B"),
    TCode {
        name: "scale",
        forms: &[Form { regs: 2, lits: 2, optional: 1, syntax: "scale DEST, SRC; FACTOR [, OFFSET]" }],
        doc: "DEST := SRC * FACTOR + OFFSET (OFFSET defaults to 0)",
    },
    TCode { name: "abs", forms: &[f(2, 0, "abs DEST, SRC")], doc: "DEST := |SRC|, saturating" },
    TCode { name: "neg", forms: &[f(2, 0, "neg DEST, SRC")], doc: "DEST := -SRC, saturating" },
    TCode {
        name: "sqrt",
        forms: &[f(2, 0, "sqrt DEST, SRC")],
        doc: "DEST := square root of SRC, rounded down; 0 where SRC < 0",
    },
    TCode {
        name: "clamp",
        forms: &[f(2, 2, "clamp DEST, SRC; LO, HI"), f(4, 0, "clamp DEST, SRC, LO, HI")],
        doc: "DEST := min(max(SRC, LO), HI)",
    },
    TCode {
        name: "lerp",
        forms: &[f(4, 0, "lerp DEST, T, A, B"), f(2, 2, "lerp DEST, T; A, B")],
        doc: "DEST := A + (B - A) * T",
    },
    binary!("lt", "DEST := 1 where A < B, else 0"),
    binary!("le", "DEST := 1 where A <= B, else 0"),
    binary!("gt", "DEST := 1 where A > B, else 0"),
    binary!("ge", "DEST := 1 where A >= B, else 0"),
    binary!("eq", "DEST := 1 where A = B, else 0"),
    binary!("ne", "DEST := 1 where A != B, else 0"),
    cond!("if_lt", "disable the pixels where not A < B, until the matching else or endif"),
    cond!("if_le", "disable the pixels where not A <= B"),
    cond!("if_gt", "disable the pixels where not A > B"),
    cond!("if_ge", "disable the pixels where not A >= B"),
    cond!("if_eq", "disable the pixels where not A = B"),
    cond!("if_ne", "disable the pixels where not A != B"),
    TCode {
        name: "else",
        forms: &[f(0, 0, "else")],
        doc: "enable exactly the pixels the matching if disabled",
    },
    TCode { name: "endif", forms: &[f(0, 0, "endif")], doc: "re-enable the pixels the matching if disabled" },
    TCode {
        name: "swave",
        forms: &[f(3, 3, "swave DEST, X, WIDTH; PHASE, FREQ, DUTY")],
        doc: "antialiased square wave along X: high for DUTY of each period, box-filtered over WIDTH",
    },
    TCode { name: "floor", forms: &[f(2, 0, "floor DEST, X")], doc: "DEST := the largest integer <= X" },
    TCode { name: "frac", forms: &[f(2, 0, "frac DEST, X")], doc: "DEST := X - floor(X), in [0, 1)" },
    TCode {
        name: "sin",
        forms: &[f(2, 0, "sin DEST, X")],
        doc: "DEST := sin(2 pi X): X in turns; within 2^-15",
    },
    TCode {
        name: "cos",
        forms: &[f(2, 0, "cos DEST, X")],
        doc: "DEST := cos(2 pi X): X in turns; within 2^-15",
    },
    TCode {
        name: "noise",
        forms: &[f(3, 0, "noise DEST, X, Y")],
        doc: "2D gradient noise, unit lattice, in [-1, 1], mean 0",
    },
    TCode {
        name: "noise3",
        forms: &[f(4, 0, "noise3 DEST, X, Y, Z")],
        doc: "3D gradient noise (Z is often Time), unit lattice, in [-1, 1], mean 0",
    },
    TCode {
        name: "fnoise",
        forms: &[f(4, 3, "fnoise DEST, X, Y, WIDTH; OCTAVES, FREQ, GAIN")],
        doc: "fractal 2D noise; each octave rolls off to its mean as WIDTH times its frequency nears 1/2",
    },
    TCode {
        name: "fnoise3",
        forms: &[f(5, 3, "fnoise3 DEST, X, Y, Z, WIDTH; OCTAVES, FREQ, GAIN")],
        doc: "fractal 3D noise with per-octave roll-off",
    },
    TCode {
        name: "sines",
        forms: &[f(3, 3, "sines DEST, X, Y; TERMS, FREQ, GAIN")],
        doc: "Gardner's sum of sines: phase-coupled sums along X and along Y, multiplied; in [0, 1]",
    },
    TCode {
        name: "julia",
        forms: &[f(3, 3, "julia DEST, X, Y; CR, CI, ITERATIONS")],
        doc: "the Julia set of z^2 + c from z = X + iY: the fraction of ITERATIONS with |z| < 2",
    },
    TCode {
        name: "cells",
        forms: &[f(3, 0, "cells DEST, X, Y")],
        doc: "cellular noise: distance to the nearest feature point (one per unit cell), in [0, 1]",
    },
    TCode {
        name: "spline",
        forms: &[Form { regs: 2, lits: 64, optional: 60, syntax: "spline DEST, X; K0, K1, K2, K3, ..." }],
        doc: "Catmull-Rom spline through 4 to 64 knots spaced evenly over X in [0, 1]",
    },
    TCode {
        name: "ctable",
        forms: &[Form {
            regs: 4,
            lits: 96,
            optional: 90,
            syntax: "ctable R, G, B, X; R0, G0, B0, R1, G1, B1, ...",
        }],
        doc: "colour table: 2 to 32 RGB entries spaced evenly over X in [0, 1], interpolated linearly",
    },
    TCode {
        name: "actable",
        forms: &[Form {
            regs: 5,
            lits: 96,
            optional: 90,
            syntax: "actable R, G, B, X, WIDTH; R0, G0, B0, ...",
        }],
        doc: "antialiased colour table: the table's mean over [X - WIDTH/2, X + WIDTH/2]",
    },
];

/// The directives of the macro language; names no macro may take.
pub const DIRECTIVES: &[&str] = &["include", "macro", "endmacro", "local", "const", "param"];

pub fn find(name: &str) -> Option<&'static TCode> {
    TCODES.iter().find(|t| t.name == name)
}
