//! Loop-invariant code motion over the lowered function.

use super::*;

/// Loop-invariant code motion over the lowered function: every pure instruction of the
/// loop body whose operands are all defined before the loop moves to the end of the entry
/// block, in order (so an instruction hoisted first can feed a later one). The lowering
/// builds each operation's bounds, masks and saturation values next to their use; where
/// those derive from uniforms they are computed once per call instead of once per four
/// pixels. (Cranelift's own optimizer, which would do this, is off: see `jit`.)
pub(super) fn hoist_invariants(func: &mut Function, entry: Block, loop_blocks: &[Block]) {
    use cranelift_codegen::ir::ValueDef;
    let jump = func.layout.last_inst(entry).expect("the entry block ends in its jump");
    let insts: Vec<_> = loop_blocks.iter().flat_map(|&b| func.layout.block_insts(b)).collect();
    for inst in insts {
        let opcode = func.dfg.insts[inst].opcode();
        if opcode.can_load()
            || opcode.can_store()
            || opcode.is_call()
            || opcode.is_branch()
            || opcode.is_terminator()
            || opcode.can_trap()
            || opcode.other_side_effects()
        {
            continue;
        }
        let outside = func.dfg.inst_values(inst).all(|v| match func.dfg.value_def(v) {
            ValueDef::Result(def, _) => func.layout.inst_block(def) == Some(entry),
            ValueDef::Param(block, _) => block == entry,
            _ => false,
        });
        if outside {
            func.layout.remove_inst(inst);
            func.layout.insert_inst(inst, jump);
        }
    }
}
