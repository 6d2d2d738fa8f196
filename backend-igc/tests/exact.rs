//! The backend against the interpreter on pp5sim: every primitive on every pair of small
//! values and on the edges of the wide formats, random programs (with the allocator's
//! checker on), random programs in a pixel memory small enough that most must swap, and a
//! checker that catches a broken allocation.

use backend_igc::check::CheckError;
use backend_igc::{alloc, check, compile, lower, CompileError, Level, Options, Pp5};
use pp5sim::command::Command;
use tcir::cases::{every_op, pairs, values};
use tcir::engine::{Engine, Interp};
use tcir::harness;
use tcir::random::{self, Rng, Shape};
use tcir::{Analyzed, Type, Verified};

fn t(s: &str) -> Type {
    Type::parse(s).expect("a type").expect("not empty")
}

fn checked(memory_bits: usize) -> Options {
    Options { memory_bits, check: true, ..Options::default() }
}

fn agree_on(
    program: &Verified,
    a: &Analyzed,
    options: &Options,
    params: &[i64],
    inputs: &[Vec<i64>],
    len: usize,
) {
    let engine =
        Pp5::compile(a, options).unwrap_or_else(|e| panic!("{e}\n{}", tcir::text::print(program.program())));
    let cols: Vec<&[i64]> = inputs.iter().map(|c| c.as_slice()).collect();
    if let Err(e) = harness::agree(&Interp::new(program), &engine, params, &cols, len) {
        panic!("{e}\n{}\n{}", tcir::text::print(program.program()), engine.compiled().script);
    }
}

fn exhaustive(program: &Verified) {
    let (ta, tb) = (program.inputs.as_slice()[0].ty, program.inputs.as_slice()[1].ty);
    let (a, b) = pairs(&values(ta), &values(tb));
    let len = a.len();
    agree_on(program, &Analyzed::new(program.clone()), &checked(208), &[], &[a, b], len);
}

#[test]
fn every_primitive_on_every_pair_of_small_values() {
    let small: Vec<Type> =
        ["u1.0", "u0.3", "s0.0", "s1.1", "s2.2", "u4.0", "s3.0"].iter().map(|s| t(s)).collect();
    let results: Vec<Type> = ["u0.3", "s1.2", "u3.0", "s0.4"].iter().map(|s| t(s)).collect();
    for &ta in &small {
        for &tb in &small {
            exhaustive(&every_op(ta, tb, &results));
        }
    }
}

#[test]
fn every_primitive_on_the_edges_of_wide_formats() {
    let wide: Vec<Type> = ["s15.16", "u32.0", "s0.31", "u0.32", "s7.8"].iter().map(|s| t(s)).collect();
    let results: Vec<Type> = ["s15.16", "u32.0", "s0.31", "u0.8"].iter().map(|s| t(s)).collect();
    for &ta in &wide {
        for &tb in &wide {
            exhaustive(&every_op(ta, tb, &results));
        }
    }
}

fn random_programs(seed: u64, count: usize, memory_bits: impl Fn(&Analyzed) -> usize) -> usize {
    let mut rng = Rng::new(seed);
    let mut swapped = 0;
    for i in 0..count {
        let shape = Shape { insts: 8 + (i % 5) * 8, ..Shape::default() };
        let program = if i % 4 == 0 {
            random::texture_program(&mut rng, shape)
        } else {
            random::program(&mut rng, shape)
        };
        let a = Analyzed::optimized(&program);
        let options = checked(memory_bits(&a));
        let len = 300;
        let inputs = random::inputs(&mut rng, program.program(), len);
        let params = random::params(&mut rng, program.program());
        match backend_igc::compile(&a, &options) {
            Ok(c) => {
                let stats = c.stats();
                swapped += (stats.transfers > 0) as usize;
                // The cycle bound bounds this allocation, swapping or not.
                assert!(
                    c.cycles_bound() <= stats.cycles,
                    "bound {} above {} cycles\n{}",
                    c.cycles_bound(),
                    stats.cycles,
                    tcir::text::print(program.program())
                );
            }
            Err(CompileError::TooBig { .. }) if options.memory_bits < 208 => continue,
            Err(e) => panic!("{e}\n{}", tcir::text::print(program.program())),
        }
        agree_on(&program, &a, &options, &params, &inputs, len);
    }
    swapped
}

/// `count` random programs from `seed`, ten to a compiled program (`harness::batch`), every
/// other batch optimized and the others as written (which isolates the backend); one in
/// four of the library's generators and operators as well as primitives.
fn batched_random_programs(seed: u64, count: usize) {
    let mut rng = Rng::new(seed);
    let mut done = 0;
    let mut batch_no = 0;
    while done < count {
        let n = 10.min(count - done);
        let programs: Vec<Verified> = (0..n)
            .map(|i| {
                let shape = Shape { insts: 8 + ((done + i) % 5) * 8, ..Shape::default() };
                if (done + i) % 4 == 0 {
                    random::texture_program(&mut rng, shape)
                } else {
                    random::program(&mut rng, shape)
                }
            })
            .collect();
        let program = harness::batch(&programs);
        let a =
            if batch_no % 2 == 0 { Analyzed::optimized(&program) } else { Analyzed::new(program.clone()) };
        let len = 257;
        let inputs = random::inputs(&mut rng, program.program(), len);
        let params = random::params(&mut rng, program.program());
        agree_on(&program, &a, &checked(208), &params, &inputs, len);
        done += n;
        batch_no += 1;
    }
}

/// How many random programs each of the two tests below runs (5,000 unless
/// `PP5_DIFF_PROGRAMS` says otherwise): two tests, so that two cores run at once.
fn programs_per_test() -> usize {
    std::env::var("PP5_DIFF_PROGRAMS").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000) / 2
}

#[test]
fn random_programs_are_bit_exact_first_half() {
    batched_random_programs(0x1997, programs_per_test());
}

#[test]
fn random_programs_are_bit_exact_second_half() {
    batched_random_programs(0x1992, programs_per_test());
}

#[test]
fn random_programs_are_bit_exact_at_o0() {
    let mut rng = Rng::new(5);
    for i in 0..150 {
        let shape = Shape { insts: 8 + (i % 4) * 8, ..Shape::default() };
        let program = random::program(&mut rng, shape);
        let a = Analyzed::new(program.clone());
        let options = Options { level: Level::O0, ..checked(208) };
        let len = 200;
        let inputs = random::inputs(&mut rng, program.program(), len);
        let params = random::params(&mut rng, program.program());
        agree_on(&program, &a, &options, &params, &inputs, len);
    }
}

/// The least memory in which every command fits alone: then almost every program swaps.
fn tight(a: &Analyzed) -> usize {
    alloc::least_memory(&lower::lower(a)).clamp(64, 208)
}

#[test]
fn random_programs_swap_in_a_small_memory_and_stay_exact() {
    let swapped = random_programs(2, 300, tight);
    assert!(swapped >= 200, "only {swapped} of 300 programs swapped");
}

#[test]
fn the_checker_catches_a_broken_allocation() {
    let mut rng = Rng::new(3);
    let mut caught = 0;
    let mut kinds = std::collections::HashSet::new();
    for _ in 0..50 {
        let program = random::program(&mut rng, Shape { insts: 30, ..Shape::default() });
        let a = Analyzed::optimized(&program);
        let code = lower::lower(&a);
        let memory = tight(&a);
        let Ok(good) = alloc::allocate(&code, memory, false) else { continue };
        check::check(&code, &good.cmds, &good.at, memory).expect("the allocator's own result checks");
        // Move the first field one command reads by a bit, or drop one transfer: either
        // makes some command read bits that are not its operand's.
        let mut bad = good.clone();
        let k = rng.below(bad.cmds.len() as u64) as usize;
        let mutation = match bad.cmds[k] {
            Command::Store { .. } | Command::Load { .. } => {
                bad.cmds.remove(k);
                for p in &mut bad.at {
                    if *p > k {
                        *p -= 1;
                    }
                }
                if matches!(good.cmds[k], Command::Store { .. }) {
                    Mutation::DroppedStore
                } else {
                    Mutation::DroppedLoad
                }
            }
            c => {
                let Some(first) = c.uses().first().copied() else { continue };
                let mut done = false;
                bad.cmds[k] = c.map(|mut l| {
                    if l == first && !std::mem::replace(&mut done, true) {
                        l.offset = if l.offset > 0 { l.offset - 1 } else { l.offset + 1 };
                    }
                    l
                });
                Mutation::ShiftedRead
            }
        };
        if bad.cmds == good.cmds {
            continue;
        }
        let error = check::check(&code, &bad.cmds, &bad.at, memory).err().unwrap_or_else(|| {
            panic!(
                "a broken allocation passed: command {k} `{}` became `{}`",
                good.cmds[k],
                bad.cmds.get(k).map_or(String::new(), |c| c.to_string())
            )
        });
        // Each mutation breaks the allocation in its own way, and the checker says which.
        let expected = match mutation {
            // The register's only copy is then overwritten, or never reaches its output
            // block, or is loaded from a block that never received it.
            Mutation::DroppedStore => matches!(
                error,
                CheckError::ClobberedLastCopy { .. }
                    | CheckError::OutputMissing { .. }
                    | CheckError::LostBit { .. }
            ),
            // The next reader finds other bits where its operand should be.
            Mutation::DroppedLoad => {
                matches!(error, CheckError::WrongField { .. } | CheckError::LostBit { .. })
            }
            // The command reads a field one bit off its operand's (or past the memory); a
            // copy carries the wrong bits on, and the command that reads them is named.
            Mutation::ShiftedRead => {
                matches!(error, CheckError::WrongField { at, .. } | CheckError::OutOfBounds { at, .. } if at >= k)
            }
        };
        assert!(expected, "{mutation:?} of command {k} `{}` raised {error:?}", good.cmds[k]);
        kinds.insert(std::mem::discriminant(&error));
        caught += 1;
    }
    assert!(caught >= 30, "only {caught} mutations tried");
    assert!(kinds.len() >= 2, "the mutations raised only {kinds:?}");
}

/// How [`the_checker_catches_a_broken_allocation`] breaks an allocation.
#[derive(Clone, Copy, Debug)]
enum Mutation {
    DroppedStore,
    DroppedLoad,
    ShiftedRead,
}

#[test]
fn an_edited_literal_is_patched_without_compiling() {
    let mut rng = Rng::new(4);
    let mut patched = 0;
    for _ in 0..40 {
        let program = random::program(&mut rng, Shape { params: 3, ..Shape::default() });
        let a = Analyzed::optimized(&program);
        let engine = Pp5::compile(&a, &checked(208)).expect("compiles");
        patched += !engine.compiled().relocs.is_empty() as usize;
        let len = 200;
        let inputs = random::inputs(&mut rng, program.program(), len);
        let cols: Vec<&[i64]> = inputs.iter().map(|c| c.as_slice()).collect();
        for _ in 0..3 {
            let params = random::params(&mut rng, program.program());
            harness::agree(&Interp::new(&program), &engine, &params, &cols, len)
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    assert!(patched >= 20, "only {patched} programs had relocated literals");
}

#[test]
fn a_program_too_big_for_memory_is_an_error_naming_its_instruction() {
    let program = every_op(t("s15.16"), t("s15.16"), &[t("s15.16")]);
    let a = Analyzed::new(program);
    match compile(&a, &checked(40)) {
        Err(e @ CompileError::TooBig { .. }) => assert!(e.at().is_some(), "{e}"),
        other => panic!("expected TooBig, got {other:?}"),
    }
    let engine = Pp5::compile(&a, &checked(208)).expect("fits in 208 bits");
    let out = engine.run(&[], &[&[], &[]], 0).expect("an empty run");
    assert!(out.columns.iter().all(|c| c.is_empty()));
}

/// A live set beyond what pixel memory and the backing store hold together (160 values of
/// 32 bits, all needed at the end) is a diagnostic naming where, in bounded time.
#[test]
fn a_live_set_beyond_the_backing_store_is_an_error() {
    let mut b = tcir::Builder::new("hostile");
    let (iu, iv) = (b.declare_input("U", Type::DEFAULT), b.declare_input("V", Type::DEFAULT));
    let (u, v) = (b.input(iu), b.input(iv));
    let values: Vec<tcir::Value> = (0..160)
        .map(|k| {
            let c = b.constant(Type::DEFAULT, (k + 3) << 12);
            let x = b.binary(tcir::BinaryOp::Mul, u, c);
            b.binary(tcir::BinaryOp::AddWrap, x, v)
        })
        .collect();
    let mut sum = values[0];
    for &x in &values[1..] {
        sum = b.binary(tcir::BinaryOp::Xor, sum, x);
    }
    b.output("out", sum);
    let program = Verified::new(b.finish()).expect("verifies");
    let started = std::time::Instant::now();
    match compile(&Analyzed::new(program), &checked(208)) {
        Err(e @ CompileError::BackingFull { .. }) => assert!(e.at().is_some(), "{e}"),
        other => panic!("expected BackingFull, got {other:?}"),
    }
    assert!(started.elapsed().as_secs() < 10, "took {:?}", started.elapsed());
}
