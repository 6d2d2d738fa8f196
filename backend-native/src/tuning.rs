//! How the kernels are shaped for the processor they run on. Only speed depends on it: a
//! kernel computes the same bits with any tuning (the differential tests compile with one
//! to eight groups, in the encodings of the machine they run on).

use std::sync::OnceLock;

/// The limits on an optimized kernel's loop, and the instruction encodings of both tiers,
/// for a family of processors ([`Tuning::host`]: the one this process runs on). Displayed,
/// it says what it chose, so that a measurement can say what it measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tuning {
    /// The processors it is for.
    pub(crate) name: &'static str,
    /// The most groups of four pixels interleaved in one iteration of the loop.
    pub(crate) max_groups: usize,
    /// Bytes of machine code the loop may take (the entry block, which runs once per call,
    /// is not counted: 1–9 KiB on the stdlib, most of it parameters, uniform values and
    /// saturation thresholds). An optimized kernel over budget is compiled again with
    /// fewer groups, one well within it with as many more as its size predicts will fit.
    pub(crate) code_budget: usize,
    /// Whether to use AVX's VEX encodings (three-operand forms, no copies before each
    /// destructive instruction) instead of the legacy SSE ones. Cranelift 0.135 emits no
    /// 256-bit code, so AVX offers the kernels nothing else.
    pub(crate) vex: bool,
}

impl Tuning {
    /// For Intel's cores, and any processor not known otherwise: many interleaved groups
    /// hide the latency of long dependency chains, up to the size past which instruction
    /// fetch no longer keeps up with the loop; legacy SSE encodings, since a VEX variable
    /// blend is three µops there and the kernels blend at every select and saturation
    /// (docs/perf.md has the figures).
    pub(crate) const WIDE_FETCH: Tuning =
        Tuning { name: "Intel (the default)", max_groups: 8, code_budget: 60 * 1024, vex: false };

    /// For AMD's Zen cores (family 17h on): loops that fit the op cache, so fewer groups;
    /// VEX encodings, whose blends are one op there (docs/perf.md has the figures).
    pub(crate) const OP_CACHE: Tuning =
        Tuning { name: "AMD Zen", max_groups: 4, code_budget: 18 * 1024, vex: true };

    /// The tuning for the processor this process runs on, found once.
    pub fn host() -> Tuning {
        static HOST: OnceLock<Tuning> = OnceLock::new();
        *HOST.get_or_init(|| {
            let (vendor, family) = processor();
            if vendor == *b"AuthenticAMD" && family >= 0x17 {
                Tuning::OP_CACHE
            } else {
                Tuning::WIDE_FETCH
            }
        })
    }
}

impl std::fmt::Display for Tuning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "tuned for {}: up to {} groups of four pixels in {} KiB of loop, {} encodings",
            self.name,
            self.max_groups,
            self.code_budget / 1024,
            if self.vex { "VEX" } else { "SSE" }
        )
    }
}

/// The processor's vendor string and family, as CPUID gives them.
#[cfg(target_arch = "x86_64")]
fn processor() -> ([u8; 12], u32) {
    use std::arch::x86_64::__cpuid;
    let r = __cpuid(0);
    let mut vendor = [0u8; 12];
    for (i, w) in [r.ebx, r.edx, r.ecx].into_iter().enumerate() {
        vendor[4 * i..4 * i + 4].copy_from_slice(&w.to_le_bytes());
    }
    // The base family, plus the extended family where the base is 0xf.
    let eax = __cpuid(1).eax;
    let base = (eax >> 8) & 0xf;
    let family = if base == 0xf { base + ((eax >> 20) & 0xff) } else { base };
    (vendor, family)
}

/// No vendor and no family off x86-64: the default tuning.
#[cfg(not(target_arch = "x86_64"))]
fn processor() -> ([u8; 12], u32) {
    ([0; 12], 0)
}

#[cfg(test)]
mod tests {
    use super::{processor, Tuning};

    #[test]
    fn the_vendor_is_read_as_cpuid_spells_it() {
        let (vendor, family) = processor();
        if cfg!(target_arch = "x86_64") {
            // "GenuineIntel", "AuthenticAMD", "HygonGenuine", …: twelve letters, in order.
            assert!(vendor.iter().all(u8::is_ascii_alphanumeric), "{vendor:?}");
            assert!(family >= 6, "family {family:#x}");
        }
        let host = Tuning::host();
        assert!(host == Tuning::WIDE_FETCH || host == Tuning::OP_CACHE);
        assert_eq!(
            Tuning::OP_CACHE.to_string(),
            "tuned for AMD Zen: up to 4 groups of four pixels in 18 KiB of loop, VEX encodings"
        );
    }
}
