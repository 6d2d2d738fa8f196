//! Runs the strip executor compiled for the widest vector instructions this processor has.
//!
//! The executor ([`crate::sim::exec`]) is plain safe Rust over arrays of words; each variant
//! below compiles it with more target features enabled, so LLVM turns its word loops into
//! AVX-512 or AVX2 instructions. Which variant runs is decided once, by asking the processor.
//! This module is the only place in the crate with `unsafe`.
#![allow(unsafe_code)]

use crate::sim::{exec as exec_impl, Op, Strip};
use std::sync::OnceLock;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Level {
    Avx512,
    Avx2,
    Baseline,
}

fn level() -> Level {
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if std::env::var_os("PP5SIM_NO_SIMD").is_some() {
                return Level::Baseline;
            }
            // Both variants are compiled with bmi2 as well: it is detected, not assumed.
            let bmi2 = is_x86_feature_detected!("bmi2");
            if is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512bw")
                && is_x86_feature_detected!("avx512vl")
                && bmi2
            {
                return Level::Avx512;
            }
            if is_x86_feature_detected!("avx2") && bmi2 {
                return Level::Avx2;
            }
        }
        Level::Baseline
    })
}

/// The name of the vector instruction set the simulator uses on this processor.
pub fn isa_name() -> &'static str {
    match level() {
        Level::Avx512 => "AVX-512",
        Level::Avx2 => "AVX2",
        Level::Baseline => "baseline",
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx2,bmi2")]
fn exec_avx512(st: &mut Strip<'_>, ops: &[Op], origin: (i64, i64), strip: usize) {
    exec_impl(st, ops, origin, strip)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,bmi2")]
fn exec_avx2(st: &mut Strip<'_>, ops: &[Op], origin: (i64, i64), strip: usize) {
    exec_impl(st, ops, origin, strip)
}

pub(crate) fn exec(st: &mut Strip<'_>, ops: &[Op], origin: (i64, i64), strip: usize) {
    match level() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` chose Avx512 only after the processor reported avx512f, avx512bw,
        // avx512vl and bmi2 (and so avx2, which every AVX-512 processor has).
        Level::Avx512 => unsafe { exec_avx512(st, ops, origin, strip) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `level` chose Avx2 only after the processor reported avx2 and bmi2.
        Level::Avx2 => unsafe { exec_avx2(st, ops, origin, strip) },
        _ => exec_impl(st, ops, origin, strip),
    }
}
