//! The allocator's transfers against the exact optimum, on small random programs in a
//! memory small enough that they must swap.
//!
//! The optimum is found by an exhaustive search (memoised, lazy: a value is loaded only when
//! a command needs it and evicted only when a command's fields do not fit otherwise, which
//! loses nothing when a transfer costs the same at any time) over a relaxed model: memory
//! is a pool of bits, with no contiguity and no rounding of a load to whole blocks. Every
//! real allocation is also an allocation of the model at the same cost, so the model's
//! optimum is a lower bound on the best real one.

use backend_igc::{alloc, lower};
use std::collections::HashMap;
use tcir::random::{self, Rng, Shape};
use tcir::Analyzed;

struct Model {
    width: Vec<usize>,
    blocks: Vec<usize>,
    /// Per command: the registers it needs present (its fields), and those it writes.
    need: Vec<u64>,
    defs: Vec<u64>,
    /// Per command: the registers needed after it (the outputs always).
    live_after: Vec<u64>,
    outputs: u64,
    memory: usize,
}

impl Model {
    fn of(code: &lower::VCode, memory: usize) -> Option<Model> {
        if code.regs.len() > 64 {
            return None;
        }
        let set = |vs: &[lower::V]| vs.iter().fold(0u64, |m, v| m | 1 << v.reg.as_u32());
        let need: Vec<u64> = code.cmds.iter().map(|c| set(&c.uses()) | set(&c.defs())).collect();
        let defs: Vec<u64> = code.cmds.iter().map(|c| set(&c.defs())).collect();
        let outputs = code.outputs.iter().fold(0, |m, &(r, _)| m | 1 << r.as_u32());
        let mut live_after = vec![0u64; code.cmds.len()];
        let mut later = outputs;
        for k in (0..code.cmds.len()).rev() {
            live_after[k] = later;
            later |= need[k];
        }
        let width: Vec<usize> = code.regs.values().map(|&w| w as usize).collect();
        let blocks = width.iter().map(|w| w.div_ceil(32)).collect();
        let model = Model { width, blocks, need, defs, live_after, outputs, memory };
        model.need.iter().all(|&m| model.bits(m) <= memory).then_some(model)
    }

    fn members(set: u64) -> impl Iterator<Item = usize> {
        (0..64).filter(move |r| set >> r & 1 == 1)
    }

    fn bits(&self, set: u64) -> usize {
        Model::members(set).map(|r| self.width[r]).sum()
    }

    fn cost(&self, set: u64) -> usize {
        Model::members(set).map(|r| self.blocks[r]).sum()
    }

    /// Every set of `candidates` whose bits reach `excess`, none of whose members can be
    /// dropped.
    fn minimal_sets(&self, candidates: &[usize], excess: usize) -> Vec<u64> {
        let mut out = Vec::new();
        let mut stack = vec![(0usize, 0u64, 0usize)];
        while let Some((i, set, bits)) = stack.pop() {
            if bits >= excess {
                if Model::members(set).all(|r| bits - self.width[r] < excess) {
                    out.push(set);
                }
                continue;
            }
            if i < candidates.len() {
                stack.push((i + 1, set, bits));
                stack.push((i + 1, set | 1 << candidates[i], bits + self.width[candidates[i]]));
            }
        }
        out
    }
}

struct Search<'a> {
    m: &'a Model,
    memo: HashMap<(usize, u64, u64, u64), usize>,
    /// States the search may still visit; it gives up when none are left.
    budget: usize,
}

impl Search<'_> {
    /// The fewest transfers from command `k` on, with `present` in memory, `dirty` the present
    /// ones without a good backing-store copy, and `valued` the registers that hold a value
    /// (the absent ones have it in the backing store).
    fn best(&mut self, k: usize, present: u64, dirty: u64, valued: u64) -> Option<usize> {
        let m = self.m;
        if k == m.need.len() {
            return Some(m.cost(dirty & m.outputs));
        }
        let key = (k, present, dirty, valued);
        if let Some(&c) = self.memo.get(&key) {
            return Some(c);
        }
        self.budget = self.budget.checked_sub(1)?;
        let need = m.need[k];
        let loads = m.cost(need & valued & !present);
        let with = present | need;
        let excess = m.bits(with).saturating_sub(m.memory);
        let evictions = if excess == 0 {
            vec![0]
        } else {
            let others: Vec<usize> = Model::members(present & !need).collect();
            m.minimal_sets(&others, excess)
        };
        let live = m.live_after[k];
        let mut best: Option<usize> = None;
        for evict in evictions {
            let stores = m.cost(evict & dirty & live);
            let p = with & !evict & live;
            let d = ((dirty & !evict) | m.defs[k]) & p;
            let rest = self.best(k + 1, p, d, (valued | m.defs[k]) & live)?;
            best = Some(best.map_or(loads + stores + rest, |b| b.min(loads + stores + rest)));
        }
        if let Some(b) = best {
            self.memo.insert(key, b);
        }
        best
    }
}

/// The fewest transfers for `code` in `memory` bits, if the search finishes.
fn optimum(code: &lower::VCode, memory: usize) -> Option<usize> {
    let model = Model::of(code, memory)?;
    let inputs = code.inputs.iter().fold(0u64, |m, &(r, _)| m | 1 << r.as_u32());
    Search { m: &model, memo: HashMap::new(), budget: 200_000 }.best(0, 0, 0, inputs)
}

#[test]
fn transfers_are_within_ten_percent_of_the_optimum() {
    let mut rng = Rng::new(77);
    // Totals over the programs: ours, the optimum, and the transfers no memory size avoids
    // (each input loaded once, each output stored once).
    let (mut ours, mut best, mut floor, mut solved, mut tried) = (0usize, 0usize, 0usize, 0usize, 0usize);
    while solved < 200 && tried < 5000 {
        tried += 1;
        let shape = Shape { inputs: 2, params: 1, insts: 6 + (tried % 9), outputs: 2 };
        let program = random::program(&mut rng, shape);
        let a = Analyzed::optimized(&program);
        let code = lower::lower(&a);
        // The least memory in which each command fits alone, or a block more.
        let most = alloc::least_memory(&code);
        let memory = (most + 32 * (tried % 2)).clamp(64, 208);
        let Ok(allocation) = alloc::allocate(&code, memory, false) else { continue };
        let (Some(opt), Some(base)) = (optimum(&code, memory), optimum(&code, 1 << 20)) else { continue };
        assert!(
            allocation.transfers >= opt,
            "the allocator beat the optimum ({} < {opt}): the model is wrong",
            allocation.transfers
        );
        ours += allocation.transfers;
        best += opt;
        floor += base;
        solved += 1;
    }
    assert!(solved >= 200, "only {solved} of {tried} programs were solved exactly");
    eprintln!(
        "{solved} programs: transfers {ours} (ours), {best} (optimum), {floor} needed in any memory; \
         beyond those, {} against {}",
        ours - floor,
        best - floor
    );
    assert!(ours * 100 <= best * 110, "ours {ours} against an optimum of {best}: more than 10% over");
}
