//! The boundary between Rust and generated code: the only module of this crate with
//! `unsafe`. It owns the JIT memory, and calls kernels only on buffers it has checked.
#![allow(unsafe_code)]

use crate::lower::{self, Helpers};
use crate::CompileError;
use cranelift_codegen::ir::types;
use cranelift_codegen::ir::{AbiParam, Signature};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Linkage, Module};
use tcir::passes::Shaped;
use tcir::Analyzed;

/// A compiled kernel: `(inputs, outputs, params, count)`.
pub(crate) type KernelFn = unsafe extern "C" fn(*const *const u32, *const *mut u32, *const u32, i64);

/// JIT memory holding one kernel; freed when dropped.
pub(crate) struct Code {
    /// Touched only when dropped; the mutex makes `Code` (and so `Kernel`) `Sync` without
    /// `unsafe`, since `JITModule` is `Send` but not `Sync`.
    module: std::sync::Mutex<Option<JITModule>>,
    pub(crate) entry: Entry,
    /// What the kernel's loop tests to go past parts of the program (see `lower::build`).
    pub(crate) shortcuts: lower::Shortcuts,
}

/// How to call a kernel: its code and the pixels one iteration of its loop computes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Entry {
    func: KernelFn,
    pub(crate) step: usize,
    /// The columns and parameters the kernel's program has: one pointer each it reads.
    inputs: usize,
    outputs: usize,
    params: usize,
}

impl std::fmt::Debug for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Code").finish_non_exhaustive()
    }
}

impl Drop for Code {
    fn drop(&mut self) {
        let module = self.module.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(module) = module.take() {
            // SAFETY: the only pointer into this memory is `entry.func`, which dies with `self`;
            // `Kernel` hands out no copies that outlive it (tiles run inside its methods).
            unsafe { module.free_memory() };
        }
    }
}

fn err(e: impl std::fmt::Display) -> CompileError {
    CompileError::Cranelift(e.to_string())
}

/// Compiles `program` (verified) into machine code for this processor, with its listing
/// where asked for: with `groups` groups of four pixels per iteration where given, else as
/// many as the tier chooses (for the optimized tier, as many as fit the code budget).
pub(crate) fn compile(
    analyzed: &Analyzed,
    tier: crate::Tier,
    groups: Option<usize>,
    disassemble: bool,
) -> Result<(Code, Option<String>), CompileError> {
    let program = &tcir::passes::shape(&analyzed.program, &analyzed.facts, lower::COSTS);
    if let Some(groups) = groups {
        return compile_groups(program, tier, groups, disassemble).map(|(code, listing, _)| (code, listing));
    }
    let mut groups = tier.groups(&program.program);
    let (mut code, mut listing, mut size) = compile_groups(program, tier, groups, disassemble)?;
    if tier == crate::Tier::Quick {
        return Ok((code, listing));
    }
    // Code size grows about linearly with the groups, so the first kernel's size predicts
    // how many fit: over budget, compile again with as many as are predicted to fit (and
    // again, if need be); within it, with as many more as are predicted to fit, kept if
    // they do (else the counts between are tried).
    let tuning = crate::tuning::Tuning::host();
    let budget = tuning.code_budget;
    // The fewest groups known to be over budget.
    let mut over = tuning.max_groups + 1;
    loop {
        if size > budget && groups > 1 {
            over = groups;
            groups = (1..groups).rev().find(|&g| predicted_size(size, over, g) <= budget).unwrap_or(1);
            (code, listing, size) = compile_groups(program, tier, groups, disassemble)?;
            continue;
        }
        let more = (groups + 1..over).take_while(|&g| predicted_size(size, groups, g) <= budget).last();
        let Some(more) = more else { return Ok((code, listing)) };
        let compiled = compile_groups(program, tier, more, disassemble)?;
        if compiled.2 <= budget {
            (code, listing, size) = compiled;
            groups = more;
        } else {
            // Grown faster than predicted: the counts between may still fit.
            over = more;
        }
    }
}

/// The loop code's size with `to` groups, from its size with `from`: linear in the groups,
/// plus 4% for each group added (minus 4% for each removed), as more values live at once
/// spill more (on the stdlib one more group took 3–17% more than linear). A prediction
/// that fits is compiled and kept only if it does.
fn predicted_size(size: usize, from: usize, to: usize) -> usize {
    size * to * (25 + to - from) / (25 * from)
}

/// Compiles `program` with `groups` groups of four pixels per iteration; returns the code,
/// its listing where asked for, and the size in bytes of its code after the entry block
/// (the loop, which the code budget bounds; the whole code at the quick tier, which does
/// not weigh it).
fn compile_groups(
    program: &Shaped,
    tier: crate::Tier,
    groups: usize,
    disassemble: bool,
) -> Result<(Code, Option<String>, usize), CompileError> {
    let mut flags = settings::builder();
    // No Cranelift optimization: `tcir::passes::optimize` has already folded, numbered and
    // simplified the program, and the lowering emits what it means to (constants built once
    // before the loop, uniform values computed there). Cranelift's e-graph pass would undo
    // the last: it rewrites vector arithmetic on splats as scalar arithmetic plus a splat,
    // rematerialized inside the loop, and folds `swiden(splat c)` to a 64-bit constant that
    // no longer matches the one-instruction `pmuldq` multiply. Measured, kernels ran as fast
    // or faster without it, and compiled 20–30% sooner.
    flags.set("opt_level", "none").map_err(err)?;
    if tier == crate::Tier::Quick {
        flags.set("regalloc_algorithm", "single_pass").map_err(err)?;
    }
    flags.set("is_pic", "false").map_err(err)?;
    if tier == crate::Tier::Optimized {
        // Block offsets, to measure the loop's code apart from the entry block's (only the
        // optimized tier weighs its size against the code budget).
        flags.set("machine_code_cfg_info", "true").map_err(err)?;
    }
    // Cranelift's IR verifier costs a sixth of a compilation; debug builds (the test suite)
    // keep it, to catch a malformed lowering at its source.
    flags.set("enable_verifier", if cfg!(debug_assertions) { "true" } else { "false" }).map_err(err)?;
    let tuning = crate::tuning::Tuning::host();
    let mut isa = cranelift_native::builder().map_err(|e| CompileError::Cranelift(e.to_string()))?;
    // With AVX-512DQ, Cranelift would also lower every i64x2 multiply to vpmullq (3 µops,
    // 15 cycles on Intel) in preference to the sign-extended pmuldq it otherwise picks for
    // a widened 32 × 32 product (1 µop): measured, the fractal noise textures ran 25–30%
    // faster without it. Whether the kernels use AVX's VEX encodings at all is the
    // processor's tuning (`Tuning::vex`).
    if cfg!(target_arch = "x86_64") {
        let avx512 = [
            "has_avx512dq",
            "has_avx512vl",
            "has_avx512f",
            "has_avx512bitalg",
            "has_avx512vbmi",
            "has_avx512vnni",
        ];
        let avx: &[&str] = if tuning.vex { &[] } else { &["has_avx_vnni", "has_fma", "has_avx2", "has_avx"] };
        for feature in avx512.iter().chain(avx) {
            isa.set(feature, "false").map_err(err)?;
        }
    }
    let isa = isa.finish(settings::Flags::new(flags)).map_err(err)?;
    let mut jb = JITBuilder::with_isa(isa, cranelift_module::default_libcall_names());
    jb.symbol("tc_binary", crate::helpers::binary as *const u8);
    jb.symbol("tc_unary", crate::helpers::unary as *const u8);
    let mut module = JITModule::new(jb);
    let ptr = module.target_config().pointer_type();
    let call_conv = module.target_config().default_call_conv;

    let helper_sig = |n: usize| {
        let mut s = Signature::new(call_conv);
        for _ in 0..n {
            s.params.push(AbiParam::new(types::I64));
        }
        s.returns.push(AbiParam::new(types::I64));
        s
    };
    let binary = module.declare_function("tc_binary", Linkage::Import, &helper_sig(6)).map_err(err)?;
    let unary = module.declare_function("tc_unary", Linkage::Import, &helper_sig(4)).map_err(err)?;

    let mut ctx = module.make_context();
    ctx.func.signature = lower::signature(ptr, call_conv);
    let helpers = Helpers {
        binary: module.declare_func_in_func(binary, &mut ctx.func),
        unary: module.declare_func_in_func(unary, &mut ctx.func),
    };
    let shortcuts = lower::build(&mut ctx.func, program, groups, helpers, module.target_config());
    ctx.set_disasm(disassemble);
    let id = module.declare_function("kernel", Linkage::Export, &ctx.func.signature).map_err(err)?;
    module.define_function(id, &mut ctx).map_err(|e| CompileError::Cranelift(format!("{e:?}")))?;
    let listing = ctx.compiled_code().and_then(|c| c.vcode.clone()).filter(|_| disassemble);
    // The loop's size: everything after the entry block, which runs once per call (loading
    // the parameters, computing uniform values and thresholds) and is emitted first.
    let size = ctx.compiled_code().map_or(0, |c| {
        let entry = c.bb_starts.get(1).copied().unwrap_or(0) as usize;
        c.code_buffer().len() - entry
    });
    module.clear_context(&mut ctx);
    module.finalize_definitions().map_err(err)?;
    let code = module.get_finalized_function(id);
    // SAFETY: `code` is the finalized machine code of a function built with exactly the
    // signature `KernelFn` describes (lower::signature, the platform's default calling
    // convention), and it stays mapped until `Code` is dropped.
    let func = unsafe { std::mem::transmute::<*const u8, KernelFn>(code) };
    Ok((
        Code {
            module: std::sync::Mutex::new(Some(module)),
            entry: Entry {
                func,
                step: 4 * groups,
                inputs: program.program.inputs.len(),
                outputs: program.program.outputs.len(),
                params: program.program.params.len(),
            },
            shortcuts,
        },
        listing,
        size,
    ))
}

/// Runs a kernel over `count` pixels (whole iterations) of buffers that its caller has
/// checked; panics (and runs nothing) where they do not fit the kernel after all.
pub(crate) fn call(code: Entry, inputs: &[&[u32]], outputs: &mut [&mut [u32]], params: &[u32], count: usize) {
    assert!(count % code.step == 0, "kernels run whole iterations");
    assert!(
        inputs.len() == code.inputs && outputs.len() == code.outputs && params.len() == code.params,
        "one column per input and output, one value per parameter"
    );
    assert!(inputs.iter().all(|c| c.len() >= count) && outputs.iter().all(|c| c.len() >= count));
    let ins: Vec<*const u32> = inputs.iter().map(|c| c.as_ptr()).collect();
    let outs: Vec<*mut u32> = outputs.iter_mut().map(|c| c.as_mut_ptr()).collect();
    // SAFETY: the kernel's loop runs whole iterations of `step` pixels up to `count` (a
    // multiple of `step`, asserted above), so it reads `count` u32 words from each input
    // pointer and writes `count` to each output pointer, one pointer per program input and
    // output (exactly those were just checked to be passed), and reads one word per parameter
    // (as many as were checked); every slice was just checked to hold `count` values, and
    // the output slices are exclusively
    // borrowed. It touches no other memory but its own stack frame: its only other effects
    // are calls to `helpers`, which are pure functions of their arguments.
    unsafe { (code.func)(ins.as_ptr(), outs.as_ptr(), params.as_ptr(), count as i64) }
}

#[cfg(test)]
mod tests {
    use super::predicted_size;

    #[test]
    fn predicted_sizes_grow_faster_than_the_groups() {
        assert_eq!(predicted_size(30_000, 3, 3), 30_000);
        assert_eq!(predicted_size(20_000, 1, 2), 41_600);
        let budget = crate::tuning::Tuning::WIDE_FETCH.code_budget;
        // Loop sizes measured on the stdlib, on Intel: brick's three groups took 46,682
        // bytes, four 65,720; fire's six 50,797, seven 61,777; wood's three 42,321, four
        // 58,442. Only wood's fourth group fits, and only it is worth compiling.
        assert!(predicted_size(46_682, 3, 4) > budget);
        assert!(predicted_size(50_797, 6, 7) > budget);
        assert!(predicted_size(42_321, 3, 4) <= budget);
        assert!(predicted_size(42_321, 3, 4) >= 58_442 * 99 / 100);
        // Julia's five groups took 105,893 bytes, three 54,977: from five, three are the most
        // predicted to fit, and they do.
        assert!(predicted_size(105_893, 5, 4) > budget);
        assert!(predicted_size(105_893, 5, 3) <= budget);
    }
}
