//! Building the shader as a naga module: the bindings every shader shares, the prelude,
//! and the entry point's expressions and statements.
//!
//! The module is built directly rather than printed as text and parsed again: parsing is
//! the slow part of naga (most of a millisecond per hundred lines), and the module is what
//! wgpu runs. Its WGSL text, for `tcasm wgsl` and for other engines, is naga's writer's.

use naga::{
    AddressSpace, ArraySize, BinaryOperator, Binding, Block, BuiltIn, EntryPoint, Expression, Function,
    FunctionArgument, GlobalVariable, Handle, Literal, MathFunction, MemoryDecorations, ResourceBinding,
    Scalar, ShaderStage, Span, Statement, StorageAccess, StructMember, Type, TypeInner, UnaryOperator,
    VectorSize,
};
use std::collections::{HashMap, HashSet};
use std::num::NonZeroU32;
use std::sync::OnceLock;

/// An expression of the entry point.
pub type E = Handle<Expression>;

const PRELUDE: &str = include_str!("prelude.wgsl");

/// The prelude as a module, parsed once per process.
fn prelude() -> &'static naga::Module {
    static MODULE: OnceLock<naga::Module> = OnceLock::new();
    MODULE.get_or_init(|| {
        naga::front::wgsl::parse_str(PRELUDE)
            .unwrap_or_else(|e| panic!("the prelude does not parse: {}", e.emit_to_string(PRELUDE)))
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Lit {
    I32(i32),
    U32(u32),
    Bool(bool),
}

/// The entry point being built, in the module it will join.
pub struct Body {
    module: naga::Module,
    f: Function,
    emitter: naga::proc::Emitter,
    lits: HashMap<Lit, E>,
    /// Expressions of literals only, which naga's WGSL reader evaluates as it reads them.
    constant: HashSet<E>,
    /// Shift counts held in variables (see [`Body::bin`]).
    counts: HashMap<u32, E>,
    functions: HashMap<String, Handle<Function>>,
    i32: Handle<Type>,
    u32: Handle<Type>,
    wide: Option<Handle<Type>>,
    uniforms: E,
    inputs: E,
    outputs: E,
    /// The pixel this invocation computes, and the pixel count (a column's length).
    px: E,
    len: E,
}

impl Body {
    /// The prelude, the bindings (docs/wgsl.md) for `params` parameters, and the entry
    /// point's first lines: which pixel, and a return past the last.
    pub fn new(params: usize) -> Body {
        let mut module = prelude().clone();
        let span = Span::UNDEFINED;
        let mut ty = |inner| module.types.insert(Type { name: None, inner }, span);
        let i32 = ty(TypeInner::Scalar(Scalar::I32));
        let u32 = ty(TypeInner::Scalar(Scalar::U32));
        let uvec3 = ty(TypeInner::Vector { size: VectorSize::Tri, scalar: Scalar::U32 });
        let uvec4 = ty(TypeInner::Vector { size: VectorSize::Quad, scalar: Scalar::U32 });
        let rows = params.div_ceil(4).max(1) as u32;
        let size = ArraySize::Constant(NonZeroU32::new(rows).expect("at least one row"));
        let param_rows = ty(TypeInner::Array { base: uvec4, size, stride: 16 });
        let column = ty(TypeInner::Array { base: u32, size: ArraySize::Dynamic, stride: 4 });
        let member =
            |name: &str, ty, offset| StructMember { name: Some(name.into()), ty, binding: None, offset };
        let members = vec![member("len", u32, 0), member("stride", u32, 4), member("params", param_rows, 16)];
        let uniforms_ty = module.types.insert(
            Type {
                name: Some("Uniforms".into()),
                inner: TypeInner::Struct { members, span: 16 + 16 * rows },
            },
            span,
        );
        let mut global = |name: &str, space, binding, ty| {
            module.global_variables.append(
                GlobalVariable {
                    name: Some(name.into()),
                    space,
                    binding: Some(ResourceBinding { group: 0, binding }),
                    ty,
                    init: None,
                    memory_decorations: MemoryDecorations::empty(),
                },
                span,
            )
        };
        let u = global("u", AddressSpace::Uniform, 0, uniforms_ty);
        let read = AddressSpace::Storage { access: StorageAccess::LOAD };
        let inputs = global("inputs", read, 1, column);
        let write = AddressSpace::Storage { access: StorageAccess::LOAD | StorageAccess::STORE };
        let outputs = global("outputs", write, 2, column);
        let wide = module.types.iter().find(|(_, t)| t.name.as_deref() == Some("W")).map(|(h, _)| h);
        let functions = module
            .functions
            .iter()
            .filter_map(|(h, f)| Some((f.name.clone()?, h)))
            .collect::<HashMap<_, _>>();

        let mut f = Function {
            name: Some("main".into()),
            arguments: vec![FunctionArgument {
                name: Some("id".into()),
                ty: uvec3,
                binding: Some(Binding::BuiltIn(BuiltIn::GlobalInvocationId)),
            }],
            ..Function::default()
        };
        let mut pre = |e| f.expressions.append(e, span);
        let id = pre(Expression::FunctionArgument(0));
        let (uniforms, inputs, outputs) = (
            pre(Expression::GlobalVariable(u)),
            pre(Expression::GlobalVariable(inputs)),
            pre(Expression::GlobalVariable(outputs)),
        );
        let mut b = Body {
            module,
            f,
            emitter: naga::proc::Emitter::default(),
            lits: HashMap::new(),
            constant: HashSet::new(),
            counts: HashMap::new(),
            functions,
            i32,
            u32,
            wide,
            uniforms,
            inputs,
            outputs,
            // Set below, once the expressions that compute them are in.
            px: id,
            len: id,
        };
        b.emitter.start(&b.f.expressions);
        let (x, y) = (b.field(id, 0), b.field(id, 1));
        let stride = b.uniform(&[1]);
        let row = b.bin(BinaryOperator::Multiply, y, stride);
        b.px = b.bin(BinaryOperator::Add, row, x);
        b.name(b.px, "px");
        b.len = b.uniform(&[0]);
        b.name(b.len, "len");
        let past = b.bin(BinaryOperator::GreaterEqual, b.px, b.len);
        let mut accept = Block::new();
        accept.push(Statement::Return { value: None }, span);
        b.statement(Statement::If { condition: past, accept, reject: Block::new() });
        b
    }

    /// Appends `e`. An expression that is never emitted (a literal, a global, an argument)
    /// ends the run of emitted ones before it.
    fn push(&mut self, e: Expression) -> E {
        if e.needs_pre_emit() {
            self.flush();
            let h = self.f.expressions.append(e, Span::UNDEFINED);
            self.emitter.start(&self.f.expressions);
            h
        } else {
            self.f.expressions.append(e, Span::UNDEFINED)
        }
    }

    /// Appends `e`, an operation on `operands` with no effects: constant where they all are.
    fn pure(&mut self, e: Expression, operands: &[E]) -> E {
        let h = self.push(e);
        if operands.iter().all(|o| self.constant.contains(o)) {
            self.constant.insert(h);
        }
        h
    }

    /// Emits the expressions appended since the last statement.
    fn flush(&mut self) {
        if let Some((s, span)) = self.emitter.finish(&self.f.expressions) {
            self.f.body.push(s, span);
        }
    }

    fn statement(&mut self, s: Statement) {
        self.flush();
        self.f.body.push(s, Span::UNDEFINED);
        self.emitter.start(&self.f.expressions);
    }

    /// Names `e` in the text (`let NAME = ...`), where it is computed and not yet named.
    pub fn name(&mut self, e: E, name: &str) {
        if !self.f.expressions[e].needs_pre_emit()
            && !matches!(self.f.expressions[e], Expression::CallResult(_))
        {
            self.f.named_expressions.entry(e).or_insert_with(|| name.to_string());
        }
    }

    fn lit(&mut self, l: Lit) -> E {
        if let Some(&h) = self.lits.get(&l) {
            return h;
        }
        let h = self.push(Expression::Literal(match l {
            Lit::I32(v) => Literal::I32(v),
            Lit::U32(v) => Literal::U32(v),
            Lit::Bool(v) => Literal::Bool(v),
        }));
        self.lits.insert(l, h);
        self.constant.insert(h);
        h
    }

    pub fn i32(&mut self, v: i32) -> E {
        self.lit(Lit::I32(v))
    }

    pub fn u32(&mut self, v: u32) -> E {
        self.lit(Lit::U32(v))
    }

    pub fn bool(&mut self, v: bool) -> E {
        self.lit(Lit::Bool(v))
    }

    /// `left op right`. A left shift of constants takes its count from a variable: naga's
    /// WGSL reader evaluates constant expressions as it reads, and rejects a left shift
    /// that drops set bits, which the program may do (on a path its selects discard).
    pub fn bin(&mut self, op: BinaryOperator, left: E, mut right: E) -> E {
        if op == BinaryOperator::ShiftLeft && self.constant.contains(&left) && self.constant.contains(&right)
        {
            if let Expression::Literal(Literal::U32(k)) = self.f.expressions[right] {
                right = self.count(k);
            }
        }
        self.pure(Expression::Binary { op, left, right }, &[left, right])
    }

    /// The shift count `k`, read from a variable that holds it.
    fn count(&mut self, k: u32) -> E {
        if let Some(&h) = self.counts.get(&k) {
            return h;
        }
        let init = self.u32(k);
        let var = self.f.local_variables.append(
            naga::LocalVariable { name: Some(format!("shift{k}")), ty: self.u32, init: Some(init) },
            Span::UNDEFINED,
        );
        let pointer = self.push(Expression::LocalVariable(var));
        let h = self.push(Expression::Load { pointer });
        self.counts.insert(k, h);
        h
    }

    pub fn unary(&mut self, op: UnaryOperator, expr: E) -> E {
        self.pure(Expression::Unary { op, expr }, &[expr])
    }

    /// `accept` where `condition` holds, else `reject` (WGSL's `select(reject, accept, condition)`).
    pub fn select(&mut self, reject: E, accept: E, condition: E) -> E {
        self.pure(Expression::Select { condition, accept, reject }, &[condition, accept, reject])
    }

    pub fn math(&mut self, fun: MathFunction, arg: E, arg1: Option<E>) -> E {
        let operands: Vec<E> = std::iter::once(arg).chain(arg1).collect();
        self.pure(Expression::Math { fun, arg, arg1, arg2: None, arg3: None }, &operands)
    }

    /// `x`'s bits as an `i32`.
    pub fn as_i32(&mut self, x: E) -> E {
        let ty = self.i32;
        self.pure(Expression::Bitcast { expr: x, ty }, &[x])
    }

    /// `x`'s bits as a `u32`.
    pub fn as_u32(&mut self, x: E) -> E {
        let ty = self.u32;
        self.pure(Expression::Bitcast { expr: x, ty }, &[x])
    }

    /// Member or component `index` of `base`.
    pub fn field(&mut self, base: E, index: u32) -> E {
        self.pure(Expression::AccessIndex { base, index }, &[base])
    }

    /// The prelude's 64-bit integer `hi · 2^32 + lo`.
    pub fn wide(&mut self, hi: E, lo: E) -> E {
        let ty = self.wide.expect("the prelude defines W");
        self.pure(Expression::Compose { ty, components: vec![hi, lo] }, &[hi, lo])
    }

    /// Calls the prelude's function `name`.
    pub fn call(&mut self, name: &str, arguments: Vec<E>) -> E {
        let function = *self.functions.get(name).unwrap_or_else(|| panic!("the prelude has no `{name}`"));
        self.flush();
        let result = self.f.expressions.append(Expression::CallResult(function), Span::UNDEFINED);
        self.f.body.push(Statement::Call { function, arguments, result: Some(result) }, Span::UNDEFINED);
        self.emitter.start(&self.f.expressions);
        result
    }

    /// The uniform at `path` (member indices from the uniform block).
    fn uniform(&mut self, path: &[u32]) -> E {
        let mut p = self.uniforms;
        for &i in path {
            p = self.field(p, i);
        }
        self.push(Expression::Load { pointer: p })
    }

    /// Parameter `k`'s raw bits.
    pub fn param(&mut self, k: usize) -> E {
        self.uniform(&[2, (k / 4) as u32, (k % 4) as u32])
    }

    /// Where column `k` holds this pixel's value.
    fn at(&mut self, k: usize) -> E {
        if k == 0 {
            return self.px;
        }
        let k = self.u32(k as u32);
        let start = self.bin(BinaryOperator::Multiply, k, self.len);
        self.bin(BinaryOperator::Add, start, self.px)
    }

    /// Input column `k`'s bits at this pixel.
    pub fn input(&mut self, k: usize) -> E {
        let index = self.at(k);
        let pointer = self.push(Expression::Access { base: self.inputs, index });
        self.push(Expression::Load { pointer })
    }

    /// Stores `bits` (a `u32`) in output column `k` at this pixel.
    pub fn output(&mut self, k: usize, bits: E) {
        let index = self.at(k);
        let pointer = self.push(Expression::Access { base: self.outputs, index });
        self.statement(Statement::Store { pointer, value: bits });
    }

    /// The finished module: the entry point added, the prelude's unused functions and
    /// types dropped.
    pub fn finish(mut self, workgroup: u32) -> naga::Module {
        self.flush();
        let mut module = self.module;
        module.entry_points.push(EntryPoint {
            name: "main".into(),
            stage: ShaderStage::Compute,
            early_depth_test: None,
            workgroup_size: [workgroup, 1, 1],
            workgroup_size_overrides: None,
            function: self.f,
            mesh_info: None,
            task_payload: None,
            incoming_ray_payload: None,
        });
        naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
        module
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prelude_parses_and_validates() {
        let module = prelude();
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(module)
        .expect("the prelude validates");
        for name in ["w_add", "w_mul_ii", "mul_sat", "div_sat", "sqrt_sat"] {
            assert!(module.functions.iter().any(|(_, f)| f.name.as_deref() == Some(name)), "{name}");
        }
    }
}
