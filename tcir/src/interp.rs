//! The reference interpreter: the golden model of what every program means.
//!
//! It runs a verified program over a buffer of pixels held as structure of arrays: one
//! column of raw values per input, one per output. Each instruction runs over a chunk of
//! pixels at a time, and every pixel's bits come from [`crate::semantics`], so the
//! interpreter is exactly the definition, only arranged for speed.

use crate::entity::EntityRef;
use crate::ir::{Op, Program};
use crate::semantics;
use std::fmt;

/// Pixels processed together; the chunk of all values stays in the L2 cache.
const CHUNK: usize = 256;

/// Why a program cannot run on the given buffers.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InterpError {
    #[error("the program has {expected} inputs, {given} columns were given")]
    InputCount { expected: usize, given: usize },
    #[error("input `{name}` has {given} pixels, expected {expected}")]
    InputLength { name: String, expected: usize, given: usize },
    #[error("input `{name}` at pixel {pixel} holds {raw}, outside its type {ty}")]
    InputRange { name: String, pixel: usize, raw: i64, ty: String },
    #[error("the program has {expected} params, {given} values were given")]
    ParamCount { expected: usize, given: usize },
    #[error("param `{name}` holds {raw}, outside its type {ty}")]
    ParamRange { name: String, raw: i64, ty: String },
    #[error("the program has {expected} outputs, {given} columns were given")]
    OutputCount { expected: usize, given: usize },
    #[error("output `{name}` has {given} pixels, expected {expected}")]
    OutputLength { name: String, expected: usize, given: usize },
}

/// The output columns of one run, in the program's output order.
#[derive(Clone, PartialEq, Eq)]
pub struct Outputs {
    pub names: Vec<String>,
    pub columns: Vec<Vec<i64>>,
}

impl Outputs {
    /// Empty columns for `program`'s outputs, with room for `len` pixels each.
    pub fn empty(program: &Program, len: usize) -> Outputs {
        Outputs {
            names: program.outputs.iter().map(|o| o.name.clone()).collect(),
            columns: program.outputs.iter().map(|_| Vec::with_capacity(len)).collect(),
        }
    }

    /// `program`'s output columns from an engine's 32-bit words (see
    /// [`crate::engine::from_word`]): `words(k)` gives output `k`'s, pixel by pixel.
    pub fn from_words<W: IntoIterator<Item = u32>>(
        program: &Program,
        mut words: impl FnMut(usize) -> W,
    ) -> Outputs {
        let mut out = Outputs::empty(program, 0);
        for k in 0..program.outputs.len() {
            out.extend_words(program, k, words(k));
        }
        out
    }

    /// Appends 32-bit words an engine computed to output `k`'s column, as the canonical
    /// raw values of its type.
    pub fn extend_words(&mut self, program: &Program, k: usize, words: impl IntoIterator<Item = u32>) {
        let ty = program.ty(program.outputs[k].value);
        self.columns[k].extend(words.into_iter().map(|w| crate::engine::from_word(w, ty)));
    }

    pub fn get(&self, name: &str) -> Option<&[i64]> {
        self.names.iter().position(|n| n == name).map(|i| self.columns[i].as_slice())
    }
}

impl fmt::Debug for Outputs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut m = f.debug_map();
        for (n, c) in self.names.iter().zip(&self.columns) {
            m.entry(n, &format_args!("[{} pixels]", c.len()));
        }
        m.finish()
    }
}

/// Runs `program` over `len` pixels. `inputs` holds one column per program input, in order;
/// `params` one raw value per parameter.
pub fn run(program: &Program, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, InterpError> {
    check(program, params, inputs, len)?;
    let n = program.insts.len();
    let mut columns: Vec<Vec<i64>> = program.outputs.iter().map(|_| vec![0; len]).collect();
    let mut vals = vec![0i64; n * CHUNK];
    let mut start = 0;
    while start < len {
        let m = CHUNK.min(len - start);
        for (v, inst) in program.insts.iter() {
            let (done, rest) = vals.split_at_mut(v.index() * CHUNK);
            let out = &mut rest[..m];
            let col = |v: crate::ir::Value| &done[v.index() * CHUNK..v.index() * CHUNK + m];
            let ty = inst.ty;
            match inst.op {
                Op::Input(id) => out.copy_from_slice(&inputs[id.index()][start..start + m]),
                Op::Param(id) => out.fill(params[id.index()]),
                Op::Const(raw) => out.fill(raw),
                Op::Unary(op, a) => {
                    let ta = program.ty(a);
                    for (o, &x) in out.iter_mut().zip(col(a)) {
                        *o = semantics::unary(op, x, ta, ty);
                    }
                }
                Op::Binary(op, a, b) => {
                    let (ta, tb) = (program.ty(a), program.ty(b));
                    for ((o, &x), &y) in out.iter_mut().zip(col(a)).zip(col(b)) {
                        *o = semantics::binary(op, x, y, ta, tb, ty);
                    }
                }
                Op::Shift(op, a, k) => {
                    for (o, &x) in out.iter_mut().zip(col(a)) {
                        *o = semantics::shift(op, x, k, ty);
                    }
                }
                Op::Cmp(op, a, b) => {
                    for ((o, &x), &y) in out.iter_mut().zip(col(a)).zip(col(b)) {
                        *o = semantics::cmp(op, x, y);
                    }
                }
                Op::Select(c, a, b) => {
                    for (((o, &c), &x), &y) in out.iter_mut().zip(col(c)).zip(col(a)).zip(col(b)) {
                        *o = if c != 0 { x } else { y };
                    }
                }
                Op::Convert(a) => {
                    let ta = program.ty(a);
                    for (o, &x) in out.iter_mut().zip(col(a)) {
                        *o = semantics::convert(x, ta, ty);
                    }
                }
            }
        }
        for (column, o) in columns.iter_mut().zip(&program.outputs) {
            let v = o.value.index();
            column[start..start + m].copy_from_slice(&vals[v * CHUNK..v * CHUNK + m]);
        }
        start += m;
    }
    Ok(Outputs { names: program.outputs.iter().map(|o| o.name.clone()).collect(), columns })
}

/// Checks one raw value per parameter, each in its type's range: what every engine needs
/// before it runs a program.
pub fn check_params(program: &Program, params: &[i64]) -> Result<(), InterpError> {
    if params.len() != program.params.len() {
        return Err(InterpError::ParamCount { expected: program.params.len(), given: params.len() });
    }
    for (p, &raw) in program.params.values().zip(params) {
        if !p.ty.contains(raw) {
            return Err(InterpError::ParamRange { name: p.name.clone(), raw, ty: p.ty.to_string() });
        }
    }
    Ok(())
}

/// Checks the columns and parameters of a run: one column of `len` canonical raw values per
/// input, each in its type's range, and the parameters as [`check_params`] does.
pub fn check(program: &Program, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<(), InterpError> {
    check_inputs(program, inputs, len, |r, _| Some(r))?;
    check_params(program, params)
}

/// Checks one column of `len` values per input: `raw(value, type)` is the canonical raw
/// value a column's value stands for, `None` where every value of the column's type is one.
pub(crate) fn check_inputs<T: Copy>(
    program: &Program,
    inputs: &[&[T]],
    len: usize,
    raw: impl Fn(T, crate::types::Type) -> Option<i64>,
) -> Result<(), InterpError> {
    if inputs.len() != program.inputs.len() {
        return Err(InterpError::InputCount { expected: program.inputs.len(), given: inputs.len() });
    }
    for (input, column) in program.inputs.values().zip(inputs) {
        if column.len() != len {
            return Err(InterpError::InputLength {
                name: input.name.clone(),
                expected: len,
                given: column.len(),
            });
        }
        let outside = |&x: &T| raw(x, input.ty).is_some_and(|r| !input.ty.contains(r));
        if let Some(pixel) = column.iter().position(outside) {
            return Err(InterpError::InputRange {
                name: input.name.clone(),
                pixel,
                raw: raw(column[pixel], input.ty).unwrap_or_default(),
                ty: input.ty.to_string(),
            });
        }
    }
    Ok(())
}
