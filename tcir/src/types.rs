//! Fixed-point value types.
//!
//! Every value of a program has a [`Type`]: either a boolean (a per-pixel predicate) or a
//! fixed-point number of at most 32 bits. A fixed-point type `sI.F` is signed with `I` integer
//! bits and `F` fraction bits (width `1 + I + F`); `uI.F` is unsigned (width `I + F`). A value's
//! *raw* integer `r` stands for the rational number `r / 2^F`.

use std::fmt;

/// The widest fixed-point type, in bits. Nothing wider exists, so every backend can hold any
/// value in one 32-bit integer.
pub const MAX_WIDTH: u32 = 32;

/// A fixed-point number format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Fixed {
    pub signed: bool,
    pub int_bits: u8,
    pub frac_bits: u8,
}

/// The type of an IR value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Type {
    /// A per-pixel predicate: raw 0 (false) or 1 (true).
    Bool,
    Fixed(Fixed),
}

/// Why a fixed-point format is not a type.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TypeError {
    #[error("a fixed-point type has at most {MAX_WIDTH} bits, `{0}` has {1}")]
    TooWide(String, u32),
    #[error("a fixed-point type has at least one bit")]
    Empty,
}

impl Fixed {
    /// The language's default register format, signed 16.16 (`s15.16`).
    pub const DEFAULT: Fixed = Fixed { signed: true, int_bits: 15, frac_bits: 16 };

    /// A checked constructor.
    pub fn new(signed: bool, int_bits: u8, frac_bits: u8) -> Result<Fixed, TypeError> {
        let f = Fixed { signed, int_bits, frac_bits };
        match f.width() {
            0 => Err(TypeError::Empty),
            w if w > MAX_WIDTH => Err(TypeError::TooWide(f.to_string(), w)),
            _ => Ok(f),
        }
    }

    /// The number of bits a value of this type occupies.
    pub fn width(self) -> u32 {
        self.signed as u32 + self.int_bits as u32 + self.frac_bits as u32
    }

    /// The smallest raw value.
    pub fn min_raw(self) -> i64 {
        if self.signed {
            -(1i64 << (self.width() - 1))
        } else {
            0
        }
    }

    /// The largest raw value.
    pub fn max_raw(self) -> i64 {
        if self.signed {
            (1i64 << (self.width() - 1)) - 1
        } else {
            (1i64 << self.width()) - 1
        }
    }

    /// Saturates an exact raw value into this type's range.
    pub fn saturate(self, raw: i128) -> i64 {
        raw.clamp(self.min_raw() as i128, self.max_raw() as i128) as i64
    }

    /// Wraps an exact raw value into this type's range: keeps the low `width` bits, read as
    /// two's complement when signed.
    pub fn wrap(self, raw: i128) -> i64 {
        let w = self.width();
        let low = (raw as u128 & ((1u128 << w) - 1)) as i128;
        if self.signed && low >= 1i128 << (w - 1) {
            (low - (1i128 << w)) as i64
        } else {
            low as i64
        }
    }

    /// Whether `raw` lies in this type's range.
    pub fn contains(self, raw: i64) -> bool {
        (self.min_raw()..=self.max_raw()).contains(&raw)
    }

    /// The raw value of the integer one, saturated (`u0.8` has no one; its largest value
    /// stands in for it).
    pub fn one_raw(self) -> i64 {
        self.saturate(1i128 << self.frac_bits)
    }
}

impl Type {
    /// The default register type, `s15.16`.
    pub const DEFAULT: Type = Type::Fixed(Fixed::DEFAULT);

    pub fn fixed(self) -> Option<Fixed> {
        match self {
            Type::Bool => None,
            Type::Fixed(f) => Some(f),
        }
    }

    /// The number of bits a value of this type occupies.
    pub fn width(self) -> u32 {
        match self {
            Type::Bool => 1,
            Type::Fixed(f) => f.width(),
        }
    }

    pub fn min_raw(self) -> i64 {
        match self {
            Type::Bool => 0,
            Type::Fixed(f) => f.min_raw(),
        }
    }

    pub fn max_raw(self) -> i64 {
        match self {
            Type::Bool => 1,
            Type::Fixed(f) => f.max_raw(),
        }
    }

    /// Whether `raw` is a value of this type.
    pub fn contains(self, raw: i64) -> bool {
        (self.min_raw()..=self.max_raw()).contains(&raw)
    }

    /// Parses the text form: `bool`, `s15.16`, `u0.8`.
    pub fn parse(s: &str) -> Option<Result<Type, TypeError>> {
        if s == "bool" {
            return Some(Ok(Type::Bool));
        }
        let signed = match s.as_bytes().first()? {
            b's' => true,
            b'u' => false,
            _ => return None,
        };
        let (i, f) = s[1..].split_once('.')?;
        let digits = |t: &str| !t.is_empty() && t.len() <= 3 && t.bytes().all(|b| b.is_ascii_digit());
        if !digits(i) || !digits(f) {
            return None;
        }
        let (i, f): (u32, u32) = (i.parse().ok()?, f.parse().ok()?);
        if i > 255 || f > 255 {
            return Some(Err(TypeError::TooWide(s.to_string(), signed as u32 + i + f)));
        }
        Some(Fixed::new(signed, i as u8, f as u8).map(Type::Fixed))
    }
}

impl fmt::Display for Fixed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.signed { 's' } else { 'u' };
        write!(f, "{s}{}.{}", self.int_bits, self.frac_bits)
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Type::Bool => f.write_str("bool"),
            Type::Fixed(x) => x.fmt(f),
        }
    }
}

/// Writes a raw fixed-point value as its exact decimal number (every binary fraction has a
/// finite decimal expansion), so the text form loses nothing.
pub fn format_raw(raw: i64, frac_bits: u8) -> String {
    let neg = raw < 0;
    let mag = raw.unsigned_abs() as u128;
    let int = mag >> frac_bits;
    let mut frac = mag & ((1u128 << frac_bits) - 1);
    let mut out = String::new();
    if neg {
        out.push('-');
    }
    out.push_str(&int.to_string());
    out.push('.');
    if frac == 0 {
        out.push('0');
    }
    // Each step multiplies the remaining fraction by ten; it stays below 10 * 2^frac_bits,
    // which fits u128 for frac_bits <= 32.
    while frac != 0 {
        frac *= 10;
        out.push(char::from(b'0' + (frac >> frac_bits) as u8));
        frac &= (1u128 << frac_bits) - 1;
    }
    out
}

/// How [`parse_decimal`] rounds a decimal number that has no exact fixed-point value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rounding {
    /// Refuse inexact numbers.
    Exact,
    /// Round to the nearest raw value, ties away from zero.
    Nearest,
}

/// Why a decimal number has no value of a type.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LiteralError {
    #[error("`{0}` is not a decimal number")]
    Malformed(String),
    #[error("`{0}` is out of range for {1} (from {2} to {3})")]
    OutOfRange(String, Fixed, String, String),
    #[error("`{0}` has no exact value in {1}")]
    Inexact(String, Fixed),
}

/// Converts a decimal number (`-12.375`, `0.5`, `3`) to a raw value of `ty`, exactly in
/// integers.
pub fn parse_decimal(text: &str, ty: Fixed, rounding: Rounding) -> Result<i64, LiteralError> {
    let malformed = || LiteralError::Malformed(text.to_string());
    let (neg, body) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    if int.is_empty() && frac.is_empty() || !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) {
        return Err(malformed());
    }
    let out_of_range = || {
        LiteralError::OutOfRange(
            text.to_string(),
            ty,
            format_raw(ty.min_raw(), ty.frac_bits),
            format_raw(ty.max_raw(), ty.frac_bits),
        )
    };
    // The integer part; more than 12 significant digits is out of range of every type.
    let int = int.trim_start_matches('0');
    if int.len() > 12 || frac.len() > 256 {
        return Err(out_of_range());
    }
    let whole: u128 = if int.is_empty() { 0 } else { int.parse().map_err(|_| malformed())? };
    // The fraction's bits, by doubling its decimal digits: each doubling carries out the next
    // bit. Exact for any number of digits, with no floating point.
    let mut digits: Vec<u8> = frac.bytes().map(|b| b - b'0').collect();
    let mut double = || {
        let mut carry = 0;
        for d in digits.iter_mut().rev() {
            let v = *d * 2 + carry;
            *d = v % 10;
            carry = v / 10;
        }
        carry as u128
    };
    let mut part: u128 = 0;
    for _ in 0..ty.frac_bits {
        part = part << 1 | double();
    }
    let half = double();
    let rest = digits.iter().any(|&d| d != 0);
    let mut mag = (whole << ty.frac_bits) + part;
    if half != 0 || rest {
        match rounding {
            Rounding::Exact => return Err(LiteralError::Inexact(text.to_string(), ty)),
            Rounding::Nearest => mag += half,
        }
    }
    let raw = if neg { -(mag as i128) } else { mag as i128 };
    if raw < ty.min_raw() as i128 || raw > ty.max_raw() as i128 {
        return Err(out_of_range());
    }
    Ok(raw as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(s: &str) -> Fixed {
        Type::parse(s).unwrap().unwrap().fixed().unwrap()
    }

    #[test]
    fn ranges() {
        assert_eq!(fx("s15.16").min_raw(), i32::MIN as i64);
        assert_eq!(fx("s15.16").max_raw(), i32::MAX as i64);
        assert_eq!(fx("u0.32").max_raw(), u32::MAX as i64);
        assert_eq!(fx("u0.8").one_raw(), 255);
        assert_eq!(fx("s0.15").one_raw(), 32767);
        assert_eq!(fx("s15.16").one_raw(), 65536);
    }

    #[test]
    fn wrap_and_saturate() {
        let s8 = fx("s7.0");
        assert_eq!(s8.wrap(128), -128);
        assert_eq!(s8.wrap(-129), 127);
        assert_eq!(s8.saturate(1000), 127);
        assert_eq!(fx("u8.0").wrap(-1), 255);
    }

    #[test]
    fn type_text() {
        assert_eq!(Type::parse("s33.0"), Some(Err(TypeError::TooWide("s33.0".into(), 34))));
        assert_eq!(Type::parse("u0.0"), Some(Err(TypeError::Empty)));
        assert_eq!(Type::parse("x1.2"), None);
        assert_eq!(Type::parse("bool"), Some(Ok(Type::Bool)));
    }

    #[test]
    fn decimals_round_trip() {
        let t = Fixed::DEFAULT;
        for raw in [0, 1, -1, 32768, -65536, i32::MAX as i64, i32::MIN as i64, 12345678] {
            let s = format_raw(raw, t.frac_bits);
            assert_eq!(parse_decimal(&s, t, Rounding::Exact), Ok(raw), "{s}");
        }
        assert_eq!(format_raw(1, 16), "0.0000152587890625");
        assert_eq!(format_raw(-98304, 16), "-1.5");
    }

    #[test]
    fn decimal_rounding() {
        let t = Fixed::DEFAULT;
        assert_eq!(parse_decimal("0.1", t, Rounding::Nearest), Ok(6554));
        assert!(parse_decimal("0.1", t, Rounding::Exact).is_err());
        assert_eq!(parse_decimal("-0.1", t, Rounding::Nearest), Ok(-6554));
        assert_eq!(parse_decimal("32767.99999", t, Rounding::Nearest), Ok(i32::MAX as i64));
        assert!(parse_decimal("32768", t, Rounding::Nearest).is_err());
        assert_eq!(parse_decimal("-32768", t, Rounding::Nearest), Ok(i32::MIN as i64));
        assert!(parse_decimal("1e5", t, Rounding::Nearest).is_err());
        assert!(parse_decimal(".", t, Rounding::Nearest).is_err());
        assert_eq!(parse_decimal(".5", t, Rounding::Nearest), Ok(32768));
        assert!(parse_decimal("99999999999999999999", t, Rounding::Nearest).is_err());
    }
}
