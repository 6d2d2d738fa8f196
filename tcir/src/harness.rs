//! Engines against each other: comparison, the first diverging value, and shrinking.
//!
//! Every engine promises the interpreter's bits. [`compare`] checks two engines' outputs
//! on the same columns; [`expose`] makes any values of a program outputs, so an engine
//! itself reports them and [`first_divergence`] can name the first instruction where two
//! engines part; [`shrink`] reduces a failing program and its inputs to a small one that
//! still fails, ready to be a regression case.

use crate::engine::{Engine, RunError};
use crate::entity::EntityRef;
use crate::ir::{Input, InputId, Op, Output, Param, ParamId, Program, Value};
use crate::passes::dead_code;
use crate::verify::Verified;

/// Where two engines' outputs differ first: the output, the pixel, and both raw values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mismatch {
    pub output: String,
    pub pixel: usize,
    pub want: i64,
    pub got: i64,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "output `{}` at pixel {}: {} where {} was expected",
            self.output, self.pixel, self.got, self.want
        )
    }
}

/// Runs both engines on the same columns and returns the first output bit that differs
/// (outputs in order, then pixels), or `None` where they agree.
pub fn compare(
    reference: &dyn Engine,
    engine: &dyn Engine,
    params: &[i64],
    inputs: &[&[i64]],
    len: usize,
) -> Result<Option<Mismatch>, RunError> {
    let want = reference.run(params, inputs, len)?;
    let got = engine.run(params, inputs, len)?;
    for ((name, w), g) in want.names.iter().zip(&want.columns).zip(&got.columns) {
        if let Some(pixel) = (0..len).find(|&p| w[p] != g[p]) {
            return Ok(Some(Mismatch { output: name.clone(), pixel, want: w[pixel], got: g[pixel] }));
        }
    }
    Ok(None)
}

/// `program` with `values` as extra outputs, named `v3` for value 3 (after its own
/// outputs, which keep their names and order): any engine then computes and reports them.
pub fn expose(program: &Verified, values: &[Value]) -> Verified {
    let mut p: Program = program.program().clone();
    for &v in values {
        let name = v.to_string();
        if p.output(&name).is_none() {
            p.outputs.push(Output { name, value: v });
        }
    }
    Verified::by_pass(p)
}

/// How to build an engine for a program.
pub type Build<'a, E> = &'a dyn Fn(&Verified) -> Result<Box<dyn Engine>, E>;

/// The first value, in program order, whose bits two engines disagree on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Divergence {
    pub value: Value,
    pub pixel: usize,
    /// The value there on each engine, raw.
    pub a: i64,
    pub b: i64,
}

/// Runs `program` with every value exposed on two engines (built by `build_a` and
/// `build_b` from the exposed program) and returns the first value that differs, at its
/// first pixel. Values are compared in program order, so the result is where the engines
/// part, not where the difference shows. An engine that takes at most so many outputs
/// (Pixel-Planes 5's backing store holds 128 columns) is given the values `max_outputs` at
/// a time, in order.
pub fn first_divergence<E: std::fmt::Debug>(
    program: &Verified,
    build_a: Build<'_, E>,
    build_b: Build<'_, E>,
    params: &[i64],
    inputs: &[&[i64]],
    len: usize,
    max_outputs: usize,
) -> Result<Option<Divergence>, DivergeError<E>> {
    let all: Vec<Value> = program.insts.keys().collect();
    for chunk in all.chunks(max_outputs.max(1)) {
        let exposed = expose(program, chunk);
        let a = build_a(&exposed).map_err(DivergeError::Build)?;
        let b = build_b(&exposed).map_err(DivergeError::Build)?;
        let ra = a.run(params, inputs, len).map_err(DivergeError::Run)?;
        let rb = b.run(params, inputs, len).map_err(DivergeError::Run)?;
        for &v in chunk {
            let name = v.to_string();
            let (Some(ca), Some(cb)) = (ra.get(&name), rb.get(&name)) else { continue };
            if let Some(pixel) = (0..len).find(|&p| ca[p] != cb[p]) {
                return Ok(Some(Divergence { value: v, pixel, a: ca[pixel], b: cb[pixel] }));
            }
        }
    }
    Ok(None)
}

/// Why [`first_divergence`] could not compare.
#[derive(Debug, thiserror::Error)]
pub enum DivergeError<E: std::fmt::Debug> {
    #[error("an engine could not be built: {0:?}")]
    Build(E),
    #[error(transparent)]
    Run(RunError),
}

/// A failing case: a program, its parameters and its input columns (one per input).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Case {
    pub program: Verified,
    pub params: Vec<i64>,
    pub inputs: Vec<Vec<i64>>,
}

impl Case {
    pub fn len(&self) -> usize {
        self.inputs.first().map_or(0, |c| c.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The columns as the engines take them.
    pub fn columns(&self) -> Vec<&[i64]> {
        self.inputs.iter().map(|c| c.as_slice()).collect()
    }

    /// The case as a regression file: the program's IR text after comment lines giving
    /// the raw parameter values (`; params 1 -2`) and each input's column
    /// (`; input U 0 65536`). [`Case::parse`] reads it back.
    pub fn to_text(&self) -> String {
        let list = |v: &[i64]| v.iter().map(|x| format!(" {x}")).collect::<String>();
        let mut out = format!("; params{}\n", list(&self.params));
        for (input, col) in self.program.inputs.values().zip(&self.inputs) {
            out += &format!("; input {}{}\n", input.name, list(col));
        }
        out + &self.program.to_string()
    }

    /// Reads a case written by [`Case::to_text`]. A file without `; params` or `; input`
    /// lines gets the default parameters and one pixel of zeros.
    pub fn parse(text: &str) -> Result<Case, String> {
        let program = Verified::new(crate::text::parse(text).map_err(|e| e.to_string())?)
            .map_err(|errors| errors.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))?;
        let numbers = |rest: &str| -> Result<Vec<i64>, String> {
            rest.split_whitespace().map(|w| w.parse::<i64>().map_err(|e| format!("`{w}`: {e}"))).collect()
        };
        let mut params = None;
        let mut columns: Vec<(String, Vec<i64>)> = Vec::new();
        for line in text.lines().map(str::trim) {
            if let Some(rest) = line.strip_prefix("; params") {
                params = Some(numbers(rest)?);
            } else if let Some(rest) = line.strip_prefix("; input ") {
                let (name, values) = rest.split_once(' ').unwrap_or((rest, ""));
                columns.push((name.to_string(), numbers(values)?));
            }
        }
        let params = params.unwrap_or_else(|| program.default_params());
        if params.len() != program.params.len() {
            return Err(format!("{} parameters given for {}", params.len(), program.params.len()));
        }
        let len = columns.first().map_or(1, |c| c.1.len());
        let mut inputs = Vec::new();
        for input in program.inputs.values() {
            match columns.iter().find(|(n, _)| *n == input.name) {
                Some((_, col)) if col.len() == len => inputs.push(col.clone()),
                Some(_) => return Err(format!("input `{}` has a column of another length", input.name)),
                None if columns.is_empty() => inputs.push(vec![0; len]),
                None => return Err(format!("no column for input `{}`", input.name)),
            }
        }
        Ok(Case { program, params, inputs })
    }
}

/// Reduces a case that `fails` to a smaller one that still fails: one pixel (the first
/// that fails alone), one output, then instructions replaced by operands or constants and
/// constants moved towards zero, until no step helps. `fails` is asked of every candidate
/// (and should be false, not panic, where an engine errs).
pub fn shrink(case: Case, fails: &dyn Fn(&Case) -> bool) -> Case {
    let mut best = case;
    if !fails(&best) {
        return best;
    }
    // One pixel.
    if best.len() > 1 {
        if let Some(one) = (0..best.len()).map(|p| pixel(&best, p)).find(|c| fails(c)) {
            best = one;
        }
    }
    // One output.
    if best.program.outputs.len() > 1 {
        let outputs = best.program.outputs.clone();
        if let Some(c) = outputs.iter().map(|o| with_outputs(&best, vec![o.clone()])).find(|c| fails(c)) {
            best = c;
        }
    }
    // Instructions, from the last, until nothing changes.
    loop {
        let mut changed = false;
        let mut k = best.program.insts.len();
        while k > 0 {
            k -= 1;
            if k >= best.program.insts.len() {
                continue;
            }
            if let Some(c) = simpler_insts(&best, Value::new(k)).into_iter().find(|c| fails(c)) {
                best = c;
                changed = true;
            }
        }
        if !changed {
            return best;
        }
    }
}

/// The case on pixel `p` alone.
fn pixel(case: &Case, p: usize) -> Case {
    Case { inputs: case.inputs.iter().map(|c| vec![c[p]]).collect(), ..case.clone() }
}

/// The case with only these outputs, unused instructions dropped.
fn with_outputs(case: &Case, outputs: Vec<Output>) -> Case {
    let mut p: Program = (*case.program).clone();
    p.outputs = outputs;
    Case { program: Verified::by_pass(dead_code(p)), ..case.clone() }
}

/// Simpler programs for value `v`: each of its operands of its own type in its place, then
/// the constant zero, then (for a constant) half of it.
fn simpler_insts(case: &Case, v: Value) -> Vec<Case> {
    let p = &case.program;
    let inst = &p.insts[v];
    let mut ops: Vec<Op> = Vec::new();
    match inst.op {
        Op::Input(_) | Op::Param(_) => ops.push(Op::Const(0)),
        Op::Const(0) => {}
        Op::Const(c) => {
            ops.push(Op::Const(0));
            ops.push(Op::Const(c / 2));
        }
        _ => ops.push(Op::Const(0)),
    }
    let mut out: Vec<Case> = inst
        .op
        .args()
        .into_iter()
        .filter(|&a| p.ty(a) == inst.ty)
        .map(|a| replaced(case, v, Replacement::Value(a)))
        .collect();
    out.extend(ops.into_iter().map(|op| replaced(case, v, Replacement::Op(op))));
    out.retain(|c| c.program.insts.len() <= case.program.insts.len() && c != case);
    out
}

enum Replacement {
    /// Every use of the value reads this earlier value instead.
    Value(Value),
    /// The value is computed by this operation (a constant of its type).
    Op(Op),
}

fn replaced(case: &Case, v: Value, with: Replacement) -> Case {
    let mut p: Program = (*case.program).clone();
    match with {
        Replacement::Value(a) => {
            for (_, inst) in p.insts.iter_mut().filter(|&(w, _)| w > v) {
                inst.op.map_args(|x| if x == v { a } else { x });
            }
            for o in &mut p.outputs {
                if o.value == v {
                    o.value = a;
                }
            }
        }
        Replacement::Op(op) => p.insts[v].op = op,
    }
    Case { program: Verified::by_pass(dead_code(p)), ..case.clone() }
}

/// Two engines' disagreement on a case, with everything needed to reproduce it.
#[derive(Debug)]
pub struct Disagreement {
    pub reference: &'static str,
    pub engine: &'static str,
    pub mismatch: Mismatch,
    /// Each input's raw value at the pixel, and the parameters.
    pub inputs: Vec<i64>,
    pub params: Vec<i64>,
    /// The program's text.
    pub program: String,
}

impl std::fmt::Display for Disagreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} against {}: {}", self.engine, self.reference, self.mismatch)?;
        writeln!(f, "inputs there {:?}, params {:?}", self.inputs, self.params)?;
        write!(f, "{}", self.program)
    }
}

/// Why two engines could not be shown to agree.
#[derive(Debug, thiserror::Error)]
pub enum AgreeError {
    #[error("{0}")]
    Disagree(Box<Disagreement>),
    #[error("an engine failed to run: {0}")]
    Run(#[from] RunError),
}

/// Checks that `engine` gives `reference`'s bits on these columns; where it does not,
/// returns the first mismatch with the inputs at its pixel and the program.
pub fn agree(
    reference: &dyn Engine,
    engine: &dyn Engine,
    params: &[i64],
    inputs: &[&[i64]],
    len: usize,
) -> Result<(), AgreeError> {
    match compare(reference, engine, params, inputs, len)? {
        None => Ok(()),
        Some(mismatch) => Err(AgreeError::Disagree(Box::new(Disagreement {
            reference: reference.name(),
            engine: engine.name(),
            inputs: inputs.iter().map(|c| c[mismatch.pixel]).collect(),
            mismatch,
            params: params.to_vec(),
            program: engine.program().to_string(),
        }))),
    }
}

/// One program that computes all of `programs` side by side: program `k`'s inputs,
/// parameters and outputs are its own, renamed `p{k}.{name}`, in order after those of
/// the programs before it. An engine that compiles slowly (a GPU pipeline) tests many
/// programs in one compilation this way; the name of a mismatched output says which.
pub fn batch(programs: &[Verified]) -> Verified {
    let mut out = Program::new(format!("batch of {}", programs.len()));
    for (k, p) in programs.iter().enumerate() {
        let (values, inputs, params) = (out.insts.len(), out.inputs.len(), out.params.len());
        let name = |n: &str| format!("p{k}.{n}");
        out.inputs.extend(p.inputs.values().map(|i| Input { name: name(&i.name), ..i.clone() }));
        out.params.extend(p.params.values().map(|q| Param { name: name(&q.name), ..q.clone() }));
        for inst in p.insts.values() {
            let mut inst = inst.clone();
            inst.op.map_args(|v| Value::new(v.index() + values));
            match &mut inst.op {
                Op::Input(id) => *id = InputId::new(id.index() + inputs),
                Op::Param(id) => *id = ParamId::new(id.index() + params),
                _ => {}
            }
            out.insts.push(inst);
        }
        out.outputs.extend(
            p.outputs
                .iter()
                .map(|o| Output { name: name(&o.name), value: Value::new(o.value.index() + values) }),
        );
    }
    Verified::by_pass(out)
}

/// A deliberately wrong engine, for testing the tools that find wrong engines (a
/// comparison, a divergence search, shrinking): the interpreter over the program with every
/// `min` computed as a `max`.
#[derive(Debug)]
pub struct MinAsMax {
    program: Verified,
    wrong: crate::engine::Interp,
}

impl MinAsMax {
    pub fn new(program: &Verified) -> MinAsMax {
        let mut p = program.program().clone();
        for inst in p.insts.values_mut() {
            if let Op::Binary(op @ crate::ir::BinaryOp::Min, ..) = &mut inst.op {
                *op = crate::ir::BinaryOp::Max;
            }
        }
        MinAsMax { program: program.clone(), wrong: crate::engine::Interp::new(&Verified::by_pass(p)) }
    }
}

impl Engine for MinAsMax {
    fn name(&self) -> &'static str {
        "min-as-max"
    }

    fn program(&self) -> &Verified {
        &self.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<crate::interp::Outputs, RunError> {
        self.wrong.run(params, inputs, len)
    }
}
