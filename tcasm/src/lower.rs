//! Lowering: registers become SSA values, T-codes become IR instructions, and conditionals
//! become predication. A write under a conditional is `select(enabled, new, old)`, so a
//! disabled pixel keeps its old value exactly as a disabled pixel processor does.

use crate::ast::Arg;
use crate::diag::{also, Diags, Loc};
use crate::expand::{file_start, Expansion, Item, Lit, LitValue, Operand};
use crate::registers::{self, Default, Pass};
use crate::tcodes;
use std::collections::{HashMap, HashSet};
use tcir::debug::{Origin, SourceSpan};
use tcir::{BinaryOp, Builder, CmpOp, Type, UnaryOp, Value, Verified};

/// One open conditional.
struct Cond {
    /// The enable mask outside it (`None`: all pixels).
    outer: Option<Value>,
    test: Value,
    in_else: bool,
    loc: Loc,
}

struct Lowerer<'d> {
    b: Builder,
    diags: &'d mut Diags,
    regs: HashMap<String, Value>,
    params: HashMap<String, Value>,
    conds: Vec<Cond>,
    /// The enable mask now: the conjunction of the open conditionals.
    mask: Option<Value>,
    /// The output registers the program writes, which become its results.
    written: HashSet<String>,
    /// Scratch registers read, and where each was first written, to warn of writes that
    /// nothing reads (often a misspelt output register).
    read: HashSet<String>,
    scratch: Vec<(String, Loc, Expansion)>,
    writes: Vec<Write>,
    pass: Pass,
}

/// A register write, for an editor's hovers and inlay hints: which value of the program a
/// T-code leaves in a register.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Write {
    pub register: String,
    /// The destination operand as written (at the macro call, for a macro's parameter).
    pub at: Loc,
    /// The statement: in a macro's body where a macro call produced it.
    pub item: Loc,
    /// The macro calls the statement was expanded from, outermost first.
    pub expansion: Expansion,
    pub value: Value,
}

const TY: Type = Type::DEFAULT;

fn source_span(loc: &Loc) -> SourceSpan {
    SourceSpan { file: loc.file as u32, start: loc.span.start as u32, end: loc.span.end as u32 }
}

fn note_expansion(d: &mut codespan_reporting::diagnostic::Diagnostic<usize>, item: &Item) {
    for (name, loc) in item.expansion.iter().rev() {
        also(d, loc, format!("in this expansion of macro `{name}`"));
    }
}

impl Lowerer<'_> {
    fn error(&mut self, item: &Item, loc: &Loc, message: impl Into<String>, label: impl Into<String>) {
        let d = self.diags.error(loc, message, label);
        note_expansion(d, item);
    }

    fn input(&mut self, name: &str) -> Value {
        if let Some(&v) = self.regs.get(name) {
            return v;
        }
        let id = self.b.declare_input(name, TY);
        let v = self.b.input(id);
        self.regs.insert(name.to_string(), v);
        v
    }

    /// The value a register holds before this program writes it.
    fn initial(&mut self, name: &str) -> Option<Value> {
        if registers::input(name).is_some() {
            return Some(self.input(name));
        }
        let out = registers::output(name)?;
        if self.pass == Pass::Lighting {
            return Some(self.input(name));
        }
        Some(match out.default {
            Default::Input(i) => self.input(i),
            Default::Raw(raw) => self.b.constant(TY, raw),
        })
    }

    fn read(&mut self, item: &Item, op: &Operand) -> Option<Value> {
        let name = match &op.arg {
            Arg::Name(n) => n,
            Arg::Number(n) => {
                self.error(
                    item,
                    &op.loc,
                    format!("expected a register, found the number `{n}`"),
                    "literal parameters go after `;`",
                );
                return None;
            }
            Arg::Str(_) => {
                self.error(item, &op.loc, "expected a register, found a string", "not a register");
                return None;
            }
        };
        self.read.insert(name.clone());
        if let Some(&v) = self.regs.get(name) {
            return Some(v);
        }
        if let Some(v) = self.initial(name) {
            self.regs.insert(name.clone(), v);
            return Some(v);
        }
        // After an earlier error, an unwritten register is most likely that error's echo (a
        // write it dropped), so it is not reported again.
        if self.diags.has_errors() {
            return None;
        }
        let d = self.diags.error(
            &op.loc,
            format!("undefined register `{name}`"),
            "read before anything writes it",
        );
        if let Some(s) = registers::near_miss(name) {
            d.notes.push(format!("did you mean `{s}`?"));
        }
        note_expansion(d, item);
        None
    }

    fn write(&mut self, item: &Item, op: &Operand, value: Value) {
        let name = match &op.arg {
            Arg::Name(n) => n.clone(),
            _ => {
                self.error(
                    item,
                    &op.loc,
                    "expected a destination register",
                    "a number or string cannot be written",
                );
                return;
            }
        };
        if registers::input(&name).is_some() {
            self.error(
                item,
                &op.loc,
                format!("`{name}` is an input register"),
                "input registers cannot be written",
            );
            return;
        }
        let value = match self.mask {
            None => value,
            Some(mask) => {
                // A disabled pixel keeps the register's old value; a scratch register no
                // pixel has written yet holds zero.
                let old = match self.regs.get(&name) {
                    Some(&v) => v,
                    None => match self.initial(&name) {
                        Some(v) => v,
                        None => self.b.constant(TY, 0),
                    },
                };
                self.b.select(mask, value, old)
            }
        };
        if registers::output(&name).is_some() {
            self.written.insert(name.clone());
        } else if !self.regs.contains_key(&name) {
            self.scratch.push((name.clone(), op.loc.clone(), item.expansion.clone()));
        }
        self.writes.push(Write {
            register: name.clone(),
            at: op.loc.clone(),
            item: item.loc.clone(),
            expansion: item.expansion.clone(),
            value,
        });
        self.regs.insert(name, value);
    }

    fn lit(&mut self, lit: &Lit) -> Value {
        match &lit.value {
            LitValue::Const(raw) => self.b.constant(TY, *raw),
            LitValue::Param { name, raw, .. } => {
                if let Some(&v) = self.params.get(name) {
                    if let Some(id) = self.b.program.param_id(name) {
                        let spans = &mut self.b.program.debug.params[id];
                        let span = source_span(&lit.written);
                        if !spans.contains(&span) {
                            spans.push(span);
                        }
                    }
                    return v;
                }
                let id = self.b.declare_param(name, Type::DEFAULT.fixed().expect("fixed"), *raw);
                self.b.program.debug.params[id].push(source_span(&lit.written));
                let v = self.b.param(id);
                self.params.insert(name.clone(), v);
                v
            }
        }
    }

    /// Checks the item's operands against its T-code's forms; returns the form's index.
    fn form(&mut self, item: &Item) -> Option<usize> {
        let t = tcodes::find(&item.op).expect("expansion passes only built-in T-codes");
        if let Some(stray) = &item.stray {
            self.error(item, stray, "expected `,` after this operand", "missing comma");
            return None;
        }
        let (regs, lits) = (item.operands.len(), item.lits.len());
        let found =
            t.forms.iter().position(|f| f.regs == regs && (f.lits - f.optional..=f.lits).contains(&lits));
        if found.is_none() {
            let forms: Vec<String> = t.forms.iter().map(|f| format!("`{}`", f.syntax)).collect();
            let label = format!(
                "given {regs} register operand{} and {lits} literal{}",
                if regs == 1 { "" } else { "s" },
                if lits == 1 { "" } else { "s" }
            );
            let d = self.diags.error(&item.loc, format!("wrong operands for `{}`", item.op), label);
            d.notes.push(format!("expected {}", forms.join(" or ")));
            note_expansion(d, item);
        }
        found
    }

    /// Operand `i` as a value: a register, or (past the registers) literal `i - regs`.
    fn src(&mut self, item: &Item, i: usize) -> Option<Value> {
        match item.operands.get(i) {
            Some(op) => self.read(item, op),
            None => {
                let lit = item.lits.get(i - item.operands.len())?.clone();
                Some(self.lit(&lit))
            }
        }
    }

    /// Literal `i` as a compile-time count (octaves, iterations): a number written in place
    /// or a `const`, an integer in `range`. A `param` cannot be one: the count shapes the
    /// program, which a per-frame uniform must not.
    fn count(
        &mut self,
        item: &Item,
        i: usize,
        range: std::ops::RangeInclusive<u32>,
        what: &str,
    ) -> Option<u32> {
        let lit = item.lits.get(i)?.clone();
        let raw = match &lit.value {
            LitValue::Const(raw) | LitValue::Param { raw, named: false, .. } => *raw,
            LitValue::Param { name, .. } => {
                let message = format!("the number of {what} must be known when compiling");
                self.error(
                    item,
                    &lit.loc,
                    message,
                    format!("`{name}` is a per-frame parameter; define it with `const`"),
                );
                return None;
            }
        };
        let one = 1i64 << 16;
        if raw % one != 0 || !range.contains(&((raw / one) as u32)) || raw < 0 {
            let (lo, hi) = (range.start(), range.end());
            self.error(
                item,
                &lit.loc,
                format!("bad number of {what}"),
                format!("expected a whole number from {lo} to {hi}"),
            );
            return None;
        }
        Some((raw / one) as u32)
    }

    fn srcs<const N: usize>(&mut self, item: &Item, first: usize) -> Option<[Value; N]> {
        let mut out = [Value::from_u32(0); N];
        let mut ok = true;
        for (k, slot) in out.iter_mut().enumerate() {
            match self.src(item, first + k) {
                Some(v) => *slot = v,
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn item(&mut self, item: &Item) {
        let Some(_form) = self.form(item) else { return };
        let op = item.op.as_str();
        if op.starts_with("if_") || op == "else" || op == "endif" {
            return self.conditional(item);
        }
        if op == "ctable" || op == "actable" {
            return self.colour_table(item);
        }
        let value = if GENERATORS.contains(&op) { self.generator(item) } else { self.operator(item) };
        if let (Some(value), Some(dest)) = (value, item.operands.first().cloned()) {
            self.write(item, &dest, value);
        }
    }

    /// `if_*`, `else`, `endif`: the enable mask.
    fn conditional(&mut self, item: &Item) {
        let op = item.op.as_str();
        if let Some(c) = op.strip_prefix("if_").and_then(cmp_op) {
            let Some([a, b]) = self.srcs(item, 0) else { return };
            let test = self.b.cmp(c, a, b);
            let outer = self.mask;
            self.mask = Some(match outer {
                Some(m) => self.b.binary(BinaryOp::And, m, test),
                None => test,
            });
            self.conds.push(Cond { outer, test, in_else: false, loc: item.loc.clone() });
        } else if op == "else" {
            match self.conds.last_mut() {
                None => self.error(item, &item.loc, "`else` without `if`", "no conditional is open"),
                Some(c) if c.in_else => {
                    let first = c.loc.clone();
                    let d = self.diags.error(
                        &item.loc,
                        "second `else` for one `if`",
                        "a conditional has one else",
                    );
                    also(d, &first, "the conditional starts here");
                    note_expansion(d, item);
                }
                Some(c) => {
                    c.in_else = true;
                    let (outer, test) = (c.outer, c.test);
                    let not = self.b.unary(UnaryOp::Not, test);
                    self.mask = Some(match outer {
                        Some(m) => self.b.binary(BinaryOp::And, m, not),
                        None => not,
                    });
                }
            }
        } else {
            match self.conds.pop() {
                None => self.error(item, &item.loc, "`endif` without `if`", "no conditional is open"),
                Some(c) => self.mask = c.outer,
            }
        }
    }

    /// An operator's value: arithmetic, comparisons as 0 or 1, waves and shaping functions.
    fn operator(&mut self, item: &Item) -> Option<Value> {
        let op = item.op.as_str();
        if let Some(bop) = bin_op(op) {
            let [a, b] = self.srcs(item, 1)?;
            return Some(self.b.binary_to(bop, a, b, TY));
        }
        if let Some(c) = cmp_op(op) {
            let [a, b] = self.srcs(item, 1)?;
            let t = self.b.cmp(c, a, b);
            return Some(self.b.convert(t, TY));
        }
        Some(match op {
            "copy" => {
                let [a] = self.srcs(item, 1)?;
                a
            }
            "set" => {
                let [a] = self.srcs(item, 1)?;
                a
            }
            "abs" | "neg" => {
                let [a] = self.srcs(item, 1)?;
                self.b.unary(if op == "abs" { UnaryOp::Abs } else { UnaryOp::Neg }, a)
            }
            "sqrt" => {
                let [a] = self.srcs(item, 1)?;
                self.b.sqrt(a, TY)
            }
            "scale" => {
                let [x, k] = self.srcs(item, 1)?;
                let offset = match self.src(item, 3) {
                    Some(o) => o,
                    None => self.b.constant(TY, 0),
                };
                self.b.scale(x, k, offset)
            }
            "clamp" => {
                let [x, lo, hi] = self.srcs(item, 1)?;
                self.b.clamp(x, lo, hi)
            }
            "lerp" => {
                let [t, a, b] = self.srcs(item, 1)?;
                self.b.lerp(a, b, t)
            }
            "swave" => {
                let [x, w, phase, freq, duty] = self.srcs(item, 1)?;
                self.b.swave(x, w, phase, freq, duty)
            }
            "floor" | "frac" | "sin" | "cos" => {
                let [x] = self.srcs(item, 1)?;
                match op {
                    "floor" => self.b.floor(x),
                    "frac" => self.b.frac(x),
                    "sin" => self.b.sin_turns(x),
                    _ => {
                        let quarter = self.b.constant(TY, 1 << 14);
                        let x = self.b.binary(BinaryOp::AddWrap, x, quarter);
                        self.b.sin_turns(x)
                    }
                }
            }
            other => unreachable!("T-code `{other}` is in the table but not lowered"),
        })
    }

    /// A generator's value: noises, sums of sines, the Julia set, cells, splines.
    fn generator(&mut self, item: &Item) -> Option<Value> {
        let op = item.op.as_str();
        Some(match op {
            "noise" => {
                let [x, y] = self.srcs(item, 1)?;
                self.b.noise2(x, y)
            }
            "noise3" => {
                let [x, y, z] = self.srcs(item, 1)?;
                self.b.noise3(x, y, z)
            }
            "fnoise" | "fnoise3" => {
                let regs = item.operands.len();
                let octaves = self.count(item, 0, 1..=8, "octaves");
                let srcs: Option<Vec<Value>> = (1..regs).map(|i| self.src(item, i)).collect();
                let (Some(octaves), Some(srcs)) = (octaves, srcs) else { return None };
                let (freq, gain) = (self.lit(&item.lits[1]), self.lit(&item.lits[2]));
                let z = (op == "fnoise3").then(|| srcs[2]);
                let octaves = tcir::library::Octaves { count: octaves, freq, gain };
                self.b.fnoise(srcs[0], srcs[1], z, srcs[regs - 2], octaves)
            }
            "sines" => {
                let terms = self.count(item, 0, 1..=8, "terms");
                let (Some(terms), Some([x, y])) = (terms, self.srcs(item, 1)) else { return None };
                let (freq, gain) = (self.lit(&item.lits[1]), self.lit(&item.lits[2]));
                self.b.sines(x, y, terms, freq, gain)
            }
            "julia" => {
                let iterations = self.count(item, 2, 1..=64, "iterations");
                let (Some(n), Some([x, y])) = (iterations, self.srcs(item, 1)) else { return None };
                let (cr, ci) = (self.lit(&item.lits[0]), self.lit(&item.lits[1]));
                self.b.julia(x, y, cr, ci, n)
            }
            "cells" => {
                let [x, y] = self.srcs(item, 1)?;
                self.b.cells(x, y)
            }
            "spline" => {
                let [x] = self.srcs(item, 1)?;
                let knots: Vec<Value> = item.lits.clone().iter().map(|l| self.lit(l)).collect();
                self.b.spline(x, &knots)
            }
            other => unreachable!("T-code `{other}` is in the table but not lowered"),
        })
    }

    /// A colour table, plain or antialiased: three outputs.
    fn colour_table(&mut self, item: &Item) {
        let op = item.op.as_str();
        if item.lits.len() % 3 != 0 {
            let n = item.lits.len();
            self.error(
                item,
                &item.loc,
                "a colour table needs whole RGB entries",
                format!("{n} literals are not a multiple of 3"),
            );
            return;
        }
        let x = self.src(item, 3);
        let w = if op == "actable" { self.src(item, 4).map(Some) } else { Some(None) };
        let (Some(x), Some(w)) = (x, w) else { return };
        let lits: Vec<Value> = item.lits.clone().iter().map(|l| self.lit(l)).collect();
        let channels: Vec<Vec<Value>> =
            (0..3).map(|c| lits.iter().skip(c).step_by(3).copied().collect()).collect();
        let values: Vec<Value> = match w {
            Some(w) => {
                let tables: Vec<&[Value]> = channels.iter().map(|c| c.as_slice()).collect();
                self.b.tables_filtered(x, w, &tables)
            }
            None => channels.iter().map(|entries| self.b.table(x, entries)).collect(),
        };
        for (c, v) in values.into_iter().enumerate() {
            let dest = item.operands[c].clone();
            self.write(item, &dest, v);
        }
    }
}

/// The T-codes [`Lowerer::generator`] lowers.
const GENERATORS: &[&str] = &["noise", "noise3", "fnoise", "fnoise3", "sines", "julia", "cells", "spline"];

fn bin_op(name: &str) -> Option<BinaryOp> {
    match name {
        "add" => Some(BinaryOp::Add),
        "sub" => Some(BinaryOp::Sub),
        "mul" => Some(BinaryOp::Mul),
        "div" => Some(BinaryOp::Div),
        "min" => Some(BinaryOp::Min),
        "max" => Some(BinaryOp::Max),
        _ => None,
    }
}

fn cmp_op(name: &str) -> Option<CmpOp> {
    match name {
        "lt" => Some(CmpOp::Lt),
        "le" => Some(CmpOp::Le),
        "gt" => Some(CmpOp::Gt),
        "ge" => Some(CmpOp::Ge),
        "eq" => Some(CmpOp::Eq),
        "ne" => Some(CmpOp::Ne),
        _ => None,
    }
}

/// Lowers expanded items to a verified program named `name`, for `pass`, with the register
/// writes it makes. The program is `None` where any error was reported.
pub fn lower(
    items: &[Item],
    name: &str,
    files: &[String],
    pass: Pass,
    diags: &mut Diags,
) -> (Option<Verified>, Vec<Write>) {
    let mut l = Lowerer {
        b: Builder::new(name),
        diags,
        regs: HashMap::new(),
        params: HashMap::new(),
        conds: Vec::new(),
        mask: None,
        written: HashSet::new(),
        read: HashSet::new(),
        scratch: Vec::new(),
        writes: Vec::new(),
        pass,
    };
    for item in items {
        let before = l.b.program.insts.next_key();
        l.item(item);
        let origin = Origin {
            tcode: item.op.clone(),
            span: source_span(&item.loc),
            expansion: item.expansion.iter().map(|(name, at)| (name.clone(), source_span(at))).collect(),
        };
        let id = l.b.program.debug.add_origin(origin);
        let made = tcir::entity::range(before, l.b.program.insts.next_key());
        l.b.program.debug.inherit(Some(id), made);
    }
    for c in std::mem::take(&mut l.conds) {
        l.diags.error(&c.loc, "unterminated conditional", "this `if` has no `endif`");
    }
    // Reads an error dropped would make these warnings wrong; they wait for a clean file.
    let scratch = if l.diags.has_errors() { Vec::new() } else { std::mem::take(&mut l.scratch) };
    for (name, loc, expansion) in scratch {
        // Macro-local registers (renamed `name@macroN`) are the macro's business.
        if !l.read.contains(&name) && !name.contains('@') {
            let d =
                l.diags.warning(&loc, format!("`{name}` is written but never read"), "this value is unused");
            if let Some(s) = registers::near_miss(&name) {
                d.notes.push(format!("did you mean the output register `{s}`?"));
            }
            for (m, at) in expansion.iter().rev() {
                also(d, at, format!("in this expansion of macro `{m}`"));
            }
        }
    }
    let mut written = false;
    for out in registers::OUTPUTS {
        if l.written.contains(out.name) {
            let v = l.regs[out.name];
            l.b.output(out.name, v);
            written = true;
        }
    }
    if !written && !l.diags.has_errors() {
        let file = items.first().map(|i| i.loc.file).unwrap_or(0);
        let d = l.diags.error(&file_start(file), "the program writes no output register", "nothing to shade");
        d.notes.push("write D_Red, D_Green, D_Blue, Opacity or another output register".to_string());
    }
    let writes = std::mem::take(&mut l.writes);
    if l.diags.has_errors() {
        return (None, writes);
    }
    let mut program = l.b.finish();
    program.debug.files = files.to_vec();
    let program = match Verified::new(program) {
        Ok(p) => Some(p),
        Err(errors) => {
            let list: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
            l.diags.list.push(
                codespan_reporting::diagnostic::Diagnostic::bug()
                    .with_message("the front end produced an invalid program")
                    .with_notes(list),
            );
            None
        }
    };
    (program, writes)
}
