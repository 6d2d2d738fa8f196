//! The kernel function: the entry block's uniform values, the loop over groups of pixels,
//! and its shortcuts (jumps over what a uniform condition leaves unchanged, reuse of values
//! of inputs that repeat).

use super::*;
use cranelift_codegen::ir::StackSlot;
use tcir::entity::{self, PrimaryMap};
use tcir::ir::InputId;
use tcir::passes::repeats::Stretch;
use tcir::passes::skips::Skip;

/// What a kernel's loop tests to go past part of its program (see [`build`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Shortcuts {
    /// Conditional jumps over the parts a condition uniform across an iteration leaves
    /// unchanged.
    pub jumps: usize,
    /// Stretches of values of some of the inputs, reused where those inputs repeat.
    pub reuses: usize,
}

/// What a kernel's loop pays for an instruction, for [`tcir::passes::shape`]: a rough
/// count of machine instructions for four pixels. Products, quotients and roots take
/// several (widening, narrowing, saturation checks), selects and compares two, the rest one.
pub(crate) const COSTS: tcir::passes::Costs<'static> =
    tcir::passes::Costs { op: &weight, min_skip: MIN_SKIP, min_reuse: MIN_REUSE, per_kept: 3 };

/// Builds the kernel function of a shaped program; each iteration of its loop computes
/// `groups` groups of four pixels (`count` is a multiple of `4 * groups`). Returns what its
/// loop tests to go past parts of the program.
pub(crate) fn build(
    func: &mut Function,
    shaped: &Shaped,
    groups: usize,
    helpers: Helpers,
    config: TargetFrontendConfig,
) -> Shortcuts {
    let mut fbc = FunctionBuilderContext::new();
    let (lp, entry) = Loop::new(FunctionBuilder::new(func, &mut fbc), shaped, groups, helpers, config);
    let loop_blocks = lp.run(&shaped.jumps, config);
    hoist_invariants(func, entry, &loop_blocks);
    Shortcuts { jumps: shaped.jumps.len(), reuses: shaped.reused.len() }
}

/// Where a kept value lies in its stretch's slot: group g's value j of n at 16 × (g × n + j).
fn kept_at(g: usize, j: usize, n: usize) -> i32 {
    (16 * (g * n + j)) as i32
}

/// A stretch's slot and where a value lies in it: the slot, its index, the values per group.
type Kept = (StackSlot, usize, usize);

/// The kernel's loop as it is built, instruction by instruction.
struct Loop<'a, 'b> {
    l: Lowering<'a, 'b>,
    program: &'a Program,
    reused: &'a [Stretch],
    varying: &'a SecondaryMap<Value, bool>,
    groups: usize,
    ptr: ClType,
    flags: MemFlagsData,
    params: Vec<ClValue>,
    /// The loop's counter, the header block, the exit block.
    counter: ClValue,
    header: Block,
    exit: Block,
    /// Where this iteration's pixels begin: the byte offset, and each input's address.
    offset: ClValue,
    output_bases: Vec<ClValue>,
    input_addrs: PrimaryMap<InputId, ClValue>,
    /// Whether this is not the first iteration (there a reused stretch is always computed).
    later: ClValue,
    /// Where each input a reused stretch depends on held the last iteration's pixels.
    last_addrs: HashMap<InputId, ClValue>,
    /// Each group's lowered values (by value index) and its input reads.
    lanes: Vec<(Vals, Vec<ClValue>)>,
    loop_blocks: Vec<Block>,
    /// The kept values of each reused stretch that divide in `f64` after it.
    divisors: Vec<Vec<Value>>,
    /// Each reused stretch by where it starts: its index, the block where both paths meet,
    /// and its stack slot.
    reused_at: BTreeMap<usize, (usize, Block, StackSlot)>,
    /// Each reused stretch's index by where it ends.
    reuse_ends: BTreeMap<usize, usize>,
    /// Past its stretch, where a kept value lies in its slot, by value. Each read of it loads
    /// it there, so that it occupies no register in between (and the load may become the
    /// reading instruction's memory operand).
    kept: HashMap<Value, Kept>,
    /// Where a kept divisor's `f64` halves lie, likewise (the first of the two).
    kept_f64: HashMap<Value, Kept>,
    /// Each jump's landing, by where it lands: the values still read there (its block's
    /// parameters, so that whichever path arrives defines them) and its block.
    landings: BTreeMap<usize, (Vec<Value>, Block)>,
    /// Each group's values where the stretch being computed began.
    before_stretch: Vec<Vals>,
}

/// The lowering of `shaped`'s instructions into `b`. The jumps pass over the parts of the
/// program that a condition, where it holds alike on every pixel of the iteration, makes
/// compute nothing new (an escaped Julia orbit's remaining iterations): after the
/// condition, a test of all lanes of all groups and a branch to the jump's landing block,
/// whose parameters receive the values still read there: the ones the jump passes over as
/// the analysis found them (an earlier value, a constant), the others as computed before
/// the condition. Which divisions fold their clamp in ([`clamped_divisions`]) depends on
/// where jumps land and stretches begin and end.
fn lowering<'a, 'b>(b: FunctionBuilder<'b>, shaped: &'a Shaped, helpers: Helpers) -> Lowering<'a, 'b> {
    let (program, facts): (&'a Program, _) = (&shaped.program, &shaped.facts);
    let resumes: Vec<usize> = shaped
        .jumps
        .iter()
        .map(|j| j.resume)
        .chain(shaped.reused.iter().flat_map(|s| [s.start, s.end]))
        .collect();
    let (clamped_divs, clamps_done) = clamped_divisions(program, &facts.ranges, &resumes);
    Lowering {
        b,
        program,
        facts,
        helpers,
        splats: HashMap::new(),
        splats64: HashMap::new(),
        splats_f64: HashMap::new(),
        raised: HashMap::new(),
        bounds: HashMap::new(),
        clamped_divs,
        clamps_done,
        entry_jump: None,
        thresholds: HashMap::new(),
        prepared_divisor: None,
    }
}

/// Where each input a reused stretch depends on held the last iteration's pixels: `groups`
/// groups of four back, or, in the first iteration (`later` false), this one's own.
fn last_input_addrs(
    l: &mut Lowering<'_, '_>,
    reused: &[Stretch],
    input_addrs: &PrimaryMap<InputId, ClValue>,
    later: ClValue,
    groups: usize,
) -> HashMap<InputId, ClValue> {
    let mut last_addrs = HashMap::new();
    for x in reused.iter().flat_map(|s| s.inputs.iter().copied()) {
        if let std::collections::hash_map::Entry::Vacant(e) = last_addrs.entry(x) {
            let addr = input_addrs[x];
            let back = l.b.ins().iadd_imm_s(addr, -16 * groups as i64);
            e.insert(l.b.ins().select(later, back, addr));
        }
    }
    last_addrs
}

impl<'a, 'b> Loop<'a, 'b> {
    /// The entry block (parameters loaded, uniform values computed) and the loop's frame;
    /// returns the entry block too.
    fn new(
        mut b: FunctionBuilder<'b>,
        shaped: &'a Shaped,
        groups: usize,
        helpers: Helpers,
        config: TargetFrontendConfig,
    ) -> (Loop<'a, 'b>, Block) {
        // The values of some of the inputs first, a stretch for each set of inputs, where
        // `shape` found one worth it: each iteration tests whether its inputs are what they
        // were in the last one (pixels arrive in raster order: along a row V repeats, across a
        // frame Time), and where they are on every pixel of the iteration, goes past the
        // stretch and reloads the values kept from that iteration. A stretch keeps its values
        // in a stack slot of its own, which every iteration that computes them writes. Jumps
        // stay within one reused stretch or outside them all.
        let (reused, all_jumps) = (&shaped.reused, &shaped.jumps);
        let program: &'a Program = &shaped.program;
        let ptr = config.pointer_type();
        let entry = b.create_block();
        let header = b.create_block();
        let body = b.create_block();
        let exit = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.append_block_param(header, types::I64);
        b.switch_to_block(entry);
        let [ins_ptr, outs_ptr, params_ptr, count] = b.block_params(entry)[..] else {
            unreachable!("the signature has four parameters")
        };
        let flags = MemFlagsData::new();
        let bases = |b: &mut FunctionBuilder<'b>, base: ClValue, n: usize| -> Vec<ClValue> {
            (0..n).map(|i| b.ins().load(ptr, flags, base, (i * 8) as i32)).collect()
        };
        let input_bases = bases(&mut b, ins_ptr, program.inputs.len());
        let output_bases = bases(&mut b, outs_ptr, program.outputs.len());
        let params: Vec<ClValue> = (0..program.params.len())
            .map(|i| {
                let raw = b.ins().load(types::I32, flags, params_ptr, (i * 4) as i32);
                b.ins().splat(V, raw)
            })
            .collect();
        let facts = &shaped.facts;
        let mut l = lowering(b, shaped, helpers);
        // Values that depend on no input are the same for every pixel: computed once per call,
        // before the loop (a fractal noise's octave frequencies and gains, a clamped duty cycle).
        let mut vals = Vals::with_default(None);
        for k in program.insts.keys() {
            if !facts.varying[k] {
                let v = l.inst(k, &vals, &[], &params);
                vals[k] = Some(v);
            }
        }
        let zero = l.b.ins().iconst(types::I64, 0);
        l.entry_jump = Some(l.b.ins().jump(header, &[zero.into()]));

        l.b.switch_to_block(header);
        let i = l.b.block_params(header)[0];
        let more = l.b.ins().icmp(IntCC::SignedLessThan, i, count);
        l.b.ins().brif(more, body, &[], exit, &[]);

        l.b.switch_to_block(body);
        let loop_blocks = vec![body];
        let offset = l.b.ins().imul_imm_u(i, 4);
        let offset = if ptr == types::I64 { offset } else { l.b.ins().ireduce(ptr, offset) };
        let input_addrs: PrimaryMap<InputId, ClValue> =
            input_bases.iter().map(|&base| l.b.ins().iadd(base, offset)).collect();
        // Independent groups of four pixels per iteration, their instructions interleaved: the
        // out-of-order core overlaps one group's long chains (a division, a multiply's widening
        // and narrowing) with the others'. Group g reads and writes 16·g bytes further on.
        // Each instruction that reads an input loads it (the load may become its memory operand):
        // no input occupies a register or a spill slot through the iteration, and an input read
        // only where a reused stretch is computed is not read where it is gone past.
        let lanes: Vec<(Vals, Vec<ClValue>)> = (0..groups).map(|_| (vals.clone(), Vec::new())).collect();
        // Where each input a reused stretch depends on held the last iteration's pixels (in the
        // first iteration, this one's own: there the stretch is computed whatever they hold).
        let later = l.b.ins().icmp_imm_s(IntCC::NotEqual, i, 0);
        let last_addrs = last_input_addrs(&mut l, reused, &input_addrs, later, groups);
        let (divisors, reused_at, reuse_ends) = stretch_slots(&mut l, reused, groups);
        let landings = landings(&mut l, reused, all_jumps, groups);
        let lp = Loop {
            l,
            program,
            reused,
            varying: &facts.varying,
            groups,
            ptr,
            flags,
            params,
            counter: i,
            header,
            exit,
            offset,
            output_bases,
            input_addrs,
            later,
            last_addrs,
            lanes,
            loop_blocks,
            divisors,
            reused_at,
            reuse_ends,
            kept: HashMap::new(),
            kept_f64: HashMap::new(),
            landings,
            before_stretch: Vec::new(),
        };
        (lp, entry)
    }

    /// The values a stretch keeps per group: its carried values and two `f64` halves of
    /// each divisor among them.
    fn stride(&self, r: usize) -> usize {
        self.reused[r].carried.len() + 2 * self.divisors[r].len()
    }

    /// The loop's body, instruction by instruction with its shortcuts, then the outputs and
    /// the back edge. Returns the loop's blocks.
    fn run(mut self, jumps: &[Skip], config: TargetFrontendConfig) -> Vec<Block> {
        let mut jumps = jumps.iter().peekable();
        for k in 0..=self.program.insts.len() {
            if self.landings.contains_key(&k) {
                self.land(k);
            }
            if let Some(&r) = self.reuse_ends.get(&k) {
                self.end_stretch(r);
            }
            // The jump whose condition was computed just before here.
            if let Some(jump) = jumps.next_if(|j| j.cond.index() + 1 == k) {
                self.jump(jump);
            }
            if k == self.program.insts.len() {
                break;
            }
            if let Some(&(r, landing, _)) = self.reused_at.get(&k) {
                self.start_stretch(r, landing);
            }
            let v = Value::new(k);
            if self.varying[v] {
                self.compute(v);
            }
        }
        self.store_outputs();
        let next = self.l.b.ins().iadd_imm_u(self.counter, 4 * self.groups as i64);
        self.l.b.ins().jump(self.header, &[next.into()]);
        self.l.b.switch_to_block(self.exit);
        self.l.b.ins().return_(&[]);
        self.l.b.seal_all_blocks();
        self.l.b.finalize(config);
        self.loop_blocks
    }

    /// A jump's landing: every path arrives with the values still read here.
    fn land(&mut self, k: usize) {
        let (live, block) = &self.landings[&k];
        let args: Vec<BlockArg> = self
            .lanes
            .iter()
            .flat_map(|(vals, _)| live.iter().map(|&v| vals[v].expect("computed").into()))
            .collect();
        self.l.b.ins().jump(*block, &args);
        self.l.b.switch_to_block(*block);
        self.loop_blocks.push(*block);
        // Values shifted on the way here are not defined on the jumps' paths.
        self.l.raised.clear();
        let block_params = self.l.b.block_params(*block).to_vec();
        // Values computed before here and not read from here on no longer have a
        // definition on every path: forget them, so that no lowering looks through an
        // operand to one (a select on `ne`).
        for (g, (vals, _)) in self.lanes.iter_mut().enumerate() {
            for (v, inst) in self.program.insts.iter().take(k) {
                if self.varying[v] && !matches!(inst.op, Op::Input(_)) {
                    vals[v] = None;
                }
            }
            for (j, &v) in live.iter().enumerate() {
                vals[v] = Some(block_params[g * live.len() + j]);
            }
        }
    }

    /// The end of reused stretch `r`: where it was computed, its values are kept for the
    /// iterations after; where it was gone past, they are read back. Both paths meet here.
    fn end_stretch(&mut self, r: usize) {
        let s = &self.reused[r];
        let (_, landing, slot) = self.reused_at[&s.start];
        let n = self.stride(r);
        let base = s.carried.len();
        for (g, (vals, _)) in self.lanes.iter().enumerate() {
            for (j, &v) in s.carried.iter().enumerate() {
                let x = vals[v].expect("computed in the stretch");
                self.l.b.ins().stack_store(self.ptr, x, slot, kept_at(g, j, n));
            }
            for (i, &d) in self.divisors[r].iter().enumerate() {
                let y = vals[d].expect("computed in the stretch");
                let halves = self.l.divisor_f64(d, y);
                for (h, half) in halves.into_iter().enumerate() {
                    self.l.b.ins().stack_store(self.ptr, half, slot, kept_at(g, base + 2 * i + h, n));
                }
            }
        }
        self.l.b.ins().jump(landing, &[]);
        self.l.b.switch_to_block(landing);
        self.loop_blocks.push(landing);
        self.l.raised.clear();
        // The values from before the stretch as they were where it began (a jump within
        // it lands where they are parameters of a block only its computing path runs).
        for ((vals, _), before) in self.lanes.iter_mut().zip(&self.before_stretch) {
            for v in entity::keys(s.start) {
                vals[v] = before[v];
            }
            for v in entity::range(Value::new(s.start), Value::new(s.end)) {
                vals[v] = None;
            }
        }
        for (j, &v) in s.carried.iter().enumerate() {
            self.kept.insert(v, (slot, j, n));
        }
        for (i, &d) in self.divisors[r].iter().enumerate() {
            self.kept_f64.insert(d, (slot, base + 2 * i, n));
        }
    }

    /// A jump over what `jump`'s condition, holding alike on every pixel of the iteration,
    /// leaves unchanged: a test of all lanes of all groups, and a branch to its landing.
    fn jump(&mut self, jump: &Skip) {
        let c = jump.cond;
        let masks: Vec<ClValue> = (0..self.groups)
            .map(|g| match self.program.insts[c].op {
                Op::Input(id) => self.l.read_input(self.input_addrs[id], g, Type::Bool),
                _ => self.lanes[g].0[c].expect("computed"),
            })
            .collect();
        let all = masks[1..].iter().fold(masks[0], |acc, &m| {
            if jump.when {
                self.l.b.ins().band(acc, m)
            } else {
                self.l.b.ins().bor(acc, m)
            }
        });
        let (skip, stay) = (self.l.b.create_block(), self.l.b.create_block());
        if jump.when {
            let holds = self.l.b.ins().vall_true(all);
            self.l.b.ins().brif(holds, skip, &[], stay, &[]);
        } else {
            let some = self.l.b.ins().vany_true(all);
            self.l.b.ins().brif(some, stay, &[], skip, &[]);
        }
        self.l.b.switch_to_block(skip);
        self.loop_blocks.push(skip);
        let (live, block) = &self.landings[&jump.resume];
        let mut args: Vec<BlockArg> = Vec::with_capacity(live.len() * self.groups);
        for (g, (vals, _)) in self.lanes.iter().enumerate() {
            for &v in live {
                let known = jump.carried.iter().find(|c| c.0 == v).map(|c| c.1);
                let value = match known {
                    // Defined before this condition.
                    None => vals[v].expect("computed before the condition"),
                    Some(skips::Known::Value(x)) if self.kept.contains_key(&x) => {
                        let (slot, j, n) = self.kept[&x];
                        self.l.b.ins().stack_load(self.ptr, V, slot, kept_at(g, j, n))
                    }
                    Some(skips::Known::Value(x)) => match self.program.insts[x].op {
                        Op::Input(id) => self.l.read_input(self.input_addrs[id], g, self.program.ty(x)),
                        _ => vals[x].expect("computed before the condition"),
                    },
                    Some(skips::Known::Const(raw)) => {
                        let raw = if self.program.ty(v) == Type::Bool { -raw } else { raw };
                        self.l.splat(raw)
                    }
                    // Nothing past the landing depends on it here: zero will do.
                    Some(skips::Known::Any) => self.l.splat(0),
                };
                args.push(value.into());
            }
        }
        self.l.b.ins().jump(*block, &args);
        self.l.b.switch_to_block(stay);
        self.loop_blocks.push(stay);
    }

    /// The start of reused stretch `r`: where its inputs repeat, straight to its end. The
    /// test compares the first group's pixels first: where an input changes along the row
    /// (U), it fails there, after a few instructions.
    fn start_stretch(&mut self, r: usize, landing: Block) {
        self.before_stretch = self.lanes.iter().map(|(vals, _)| vals.clone()).collect();
        let compute = self.l.b.create_block();
        let mut tested = 0;
        while tested < self.groups {
            let upto = if tested == 0 { 1 } else { self.groups };
            let mut same: Option<ClValue> = None;
            for g in tested..upto {
                for &x in &self.reused[r].inputs {
                    let now = self.l.b.ins().load(V, self.flags, self.input_addrs[x], (16 * g) as i32);
                    let before = self.l.b.ins().load(V, self.flags, self.last_addrs[&x], (16 * g) as i32);
                    let eq = self.l.b.ins().icmp(IntCC::Equal, now, before);
                    same = Some(match same {
                        Some(acc) => self.l.b.ins().band(acc, eq),
                        None => eq,
                    });
                }
            }
            let mut go_on = self.l.b.ins().vall_true(same.expect("an input"));
            if tested == 0 {
                go_on = self.l.b.ins().band(go_on, self.later);
            }
            tested = upto;
            let next = if tested == self.groups { landing } else { self.l.b.create_block() };
            self.l.b.ins().brif(go_on, next, &[], compute, &[]);
            if next != landing {
                self.l.b.switch_to_block(next);
                self.loop_blocks.push(next);
            }
        }
        self.l.b.switch_to_block(compute);
        self.loop_blocks.push(compute);
    }

    /// Instruction `k`, computed per pixel, for every group.
    fn compute(&mut self, k: Value) {
        if matches!(self.program.insts[k].op, Op::Input(_)) {
            return;
        }
        for (g, (vals, inputs)) in self.lanes.iter_mut().enumerate() {
            // Inputs and kept values are loaded for the instruction that reads them, and
            // only for it (a load made here may not be on every path to a later reader).
            let args = self.program.insts[k].op.args();
            for &a in &args {
                if let Some(&(slot, j, n)) = self.kept.get(&a) {
                    vals[a] = Some(self.l.b.ins().stack_load(self.ptr, V, slot, kept_at(g, j, n)));
                } else if let Op::Input(id) = self.program.insts[a].op {
                    let addr = self.input_addrs[id];
                    vals[a] = Some(self.l.read_input(addr, g, self.program.ty(a)));
                }
            }
            if let Op::Binary(BinaryOp::Div, _, d) = self.program.insts[k].op {
                if let Some(&(slot, j, n)) = self.kept_f64.get(&d) {
                    if divides_in_f64(self.program, &self.l.facts.ranges, k) {
                        let halves = [0, 1].map(|h| {
                            self.l.b.ins().stack_load(self.ptr, types::F64X2, slot, kept_at(g, j + h, n))
                        });
                        self.l.prepared_divisor = Some(halves);
                    }
                }
            }
            let v = self.l.inst(k, vals, inputs, &self.params);
            self.l.prepared_divisor = None;
            for &a in &args {
                if self.kept.contains_key(&a) || matches!(self.program.insts[a].op, Op::Input(_)) {
                    vals[a] = None;
                }
            }
            vals[k] = Some(v);
        }
    }

    /// Every output of every group stored to its buffer.
    fn store_outputs(&mut self) {
        let offset = self.offset;
        let output_addrs: Vec<ClValue> =
            self.output_bases.iter().map(|&base| self.l.b.ins().iadd(base, offset)).collect();
        for (g, (vals, _)) in self.lanes.iter().enumerate() {
            for (o, &addr) in self.program.outputs.iter().zip(&output_addrs) {
                let mut v = match (self.kept.get(&o.value), &self.program.insts[o.value].op) {
                    (Some(&(slot, j, n)), _) => {
                        self.l.b.ins().stack_load(self.ptr, V, slot, kept_at(g, j, n))
                    }
                    (None, Op::Input(id)) => {
                        self.l.read_input(self.input_addrs[*id], g, self.program.ty(o.value))
                    }
                    (None, _) => vals[o.value].expect("every value lowered"),
                };
                if self.program.ty(o.value) == Type::Bool {
                    let one = self.l.splat(1);
                    v = self.l.b.ins().band(v, one);
                }
                self.l.b.ins().store(self.flags, v, addr, (16 * g) as i32);
            }
        }
    }
}

/// Each reused stretch's kept divisors (the kept values that divide in `f64` after it, a
/// wave's filter width: kept also as the division's two `f64` halves, converted where the
/// stretch computes), the stretches by where they start (index, the block where both paths
/// meet, stack slot), and by where they end.
#[allow(clippy::type_complexity)]
fn stretch_slots(
    l: &mut Lowering<'_, '_>,
    reused: &[Stretch],
    groups: usize,
) -> (Vec<Vec<Value>>, BTreeMap<usize, (usize, Block, StackSlot)>, BTreeMap<usize, usize>) {
    // For each, where it starts: its index, the block where both paths meet, and its stack
    // slot.
    // The kept values that divide in `f64` after their stretch (a wave's filter width):
    // kept also as the division's two `f64` halves, converted where the stretch computes.
    let divisors: Vec<Vec<Value>> = reused
        .iter()
        .map(|s| {
            s.carried
                .iter()
                .copied()
                .filter(|&d| {
                    l.program.insts.iter().skip(s.end).any(|(k, inst)| {
                        matches!(inst.op, Op::Binary(BinaryOp::Div, _, b) if b == d)
                            && divides_in_f64(l.program, &l.facts.ranges, k)
                    })
                })
                .collect()
        })
        .collect();
    let stride = |r: usize| reused[r].carried.len() + 2 * divisors[r].len();
    let reused_at: BTreeMap<usize, (usize, Block, StackSlot)> = reused
        .iter()
        .enumerate()
        .map(|(r, s)| {
            let size = (16 * groups * stride(r)) as u32;
            let slot = l.b.create_sized_stack_slot(StackSlotData::new(StackSlotKind::ExplicitSlot, size, 4));
            (s.start, (r, l.b.create_block(), slot))
        })
        .collect();
    let reuse_ends: BTreeMap<usize, usize> = reused.iter().enumerate().map(|(r, s)| (s.end, r)).collect();
    (divisors, reused_at, reuse_ends)
}

/// Each jump's landing by where it lands: the values still read there, as its block's
/// parameters (so that whichever path arrives, the main one or a jump from before an
/// earlier landing, defines them), and the block. A reused stretch's kept values are read
/// from its slot on every path instead.
fn landings(
    l: &mut Lowering<'_, '_>,
    reused: &[Stretch],
    all_jumps: &[Skip],
    groups: usize,
) -> BTreeMap<usize, (Vec<Value>, Block)> {
    // Every value still read at a landing is one of its parameters, so that whichever
    // path arrives (the main one, or a jump from before an earlier landing) defines it.
    let analysis = skips::Analysis::new(l.program);
    all_jumps
        .iter()
        .map(|j| j.resume)
        .collect::<std::collections::BTreeSet<usize>>()
        .into_iter()
        .map(|q| {
            // A reused stretch's kept values are read from its slot on every path.
            let mut live = analysis.live_across(q);
            live.retain(|v| !reused.iter().any(|s| s.end < q && s.carried.contains(v)));
            let block = l.b.create_block();
            for _ in 0..live.len() * groups {
                l.b.append_block_param(block, V);
            }
            (q, (live, block))
        })
        .collect()
}
