//! Instruction selection: one IR instruction to the vector code of one group.

use super::*;

impl Lowering<'_, '_> {
    /// A conversion of `a` (in range `ra`); `fits` where no value can saturate.
    pub(super) fn convert(&mut self, a: ClValue, ta: Type, tr: Type, ra: Range, fits: bool) -> ClValue {
        match (ta, tr) {
            (_, Type::Bool) => {
                let z = self.splat(0);
                self.b.ins().icmp(IntCC::NotEqual, a, z)
            }
            (Type::Bool, Type::Fixed(r)) => {
                let one = self.splat(r.one_raw());
                self.b.ins().band(a, one)
            }
            (Type::Fixed(f), Type::Fixed(r)) => {
                let k = r.frac_bits as i64 - f.frac_bits as i64;
                if k >= 0 {
                    // Values past [lo, hi] overflow the shift: they saturate to the ends.
                    let lo = -((-(r.min_raw() as i128)) >> k);
                    let hi = (r.max_raw() as i128) >> k;
                    if k == 0 {
                        return if fits { a } else { self.clamp_known(a, ra, lo, hi) };
                    }
                    let shifted = if k >= 32 { self.splat(0) } else { self.b.ins().ishl_imm_u(a, k) };
                    if fits {
                        return shifted;
                    }
                    self.saturate_shifted(a, shifted, ra, lo, hi, r)
                } else {
                    let s = -k;
                    let shifted = if s >= 32 {
                        if f.signed {
                            self.b.ins().sshr_imm_u(a, 31)
                        } else {
                            self.splat(0)
                        }
                    } else if f.signed {
                        self.b.ins().sshr_imm_u(a, s)
                    } else {
                        self.b.ins().ushr_imm_u(a, s)
                    };
                    if fits {
                        return shifted;
                    }
                    // The shifted value fits a signed i32 whatever `f` was.
                    let lo = (r.min_raw() as i128).max(i32::MIN as i128);
                    let hi = (r.max_raw() as i128).min(i32::MAX as i128);
                    self.clamp_known(shifted, ra.shifted_right(s as u32), lo, hi)
                }
            }
        }
    }

    pub(super) fn inst(&mut self, v: Value, vals: &Vals, inputs: &[ClValue], params: &[ClValue]) -> ClValue {
        let inst = &self.program.insts[v];
        let ty = inst.ty;
        let arg = |x: Value| vals[x].expect("operands are lowered first");
        let tyof = |x: Value| self.program.ty(x);
        match inst.op {
            Op::Input(id) => inputs[id.index()],
            Op::Param(id) => params[id.index()],
            Op::Const(raw) => {
                let raw = if ty == Type::Bool { -raw } else { raw };
                self.splat(raw)
            }
            Op::Unary(op, a) => self.unary(v, op, a, arg(a)),
            Op::Binary(op, a, b) => self.binary(v, op, a, b, vals),
            Op::Shift(op, a, n) => {
                let x = arg(a);
                let f = fixed(ty);
                match op {
                    ShiftOp::Shl => {
                        let s = self.b.ins().ishl_imm_u(x, n as i64);
                        self.wrap(s, f)
                    }
                    ShiftOp::Shr if f.signed => self.b.ins().sshr_imm_u(x, n as i64),
                    ShiftOp::Shr => self.b.ins().ushr_imm_u(x, n as i64),
                }
            }
            Op::Cmp(op, a, b) => {
                let signed = fixed(tyof(a)).signed;
                let cc = match (op, signed) {
                    (CmpOp::Eq, _) => IntCC::Equal,
                    (CmpOp::Ne, _) => IntCC::NotEqual,
                    (CmpOp::Lt, true) => IntCC::SignedLessThan,
                    (CmpOp::Le, true) => IntCC::SignedLessThanOrEqual,
                    (CmpOp::Gt, true) => IntCC::SignedGreaterThan,
                    (CmpOp::Ge, true) => IntCC::SignedGreaterThanOrEqual,
                    (CmpOp::Lt, false) => IntCC::UnsignedLessThan,
                    (CmpOp::Le, false) => IntCC::UnsignedLessThanOrEqual,
                    (CmpOp::Gt, false) => IntCC::UnsignedGreaterThan,
                    (CmpOp::Ge, false) => IntCC::UnsignedGreaterThanOrEqual,
                };
                self.b.ins().icmp(cc, arg(a), arg(b))
            }
            Op::Select(c, a, b) => self.select(c, a, b, vals),
            Op::Convert(a) => {
                let fits = ranges::fits(self.program, &self.facts.ranges, &inst.op, ty);
                self.convert(arg(a), tyof(a), ty, self.facts.ranges[a], fits)
            }
        }
    }

    /// A unary operation on `x`, the lowered `a`.
    fn unary(&mut self, v: Value, op: UnaryOp, a: Value, x: ClValue) -> ClValue {
        let inst = &self.program.insts[v];
        let ty = inst.ty;
        let tyof = |x: Value| self.program.ty(x);
        match (op, ty) {
            (UnaryOp::Not, Type::Bool) => self.b.ins().bnot(x),
            (UnaryOp::Not, Type::Fixed(f)) => {
                let n = self.b.ins().bnot(x);
                self.wrap(n, f)
            }
            (UnaryOp::Neg | UnaryOp::Abs, Type::Fixed(f)) if !f.signed => {
                if op == UnaryOp::Neg {
                    self.splat(0)
                } else {
                    x
                }
            }
            (UnaryOp::Neg | UnaryOp::Abs, Type::Fixed(f)) => {
                let neg = op == UnaryOp::Neg;
                if ranges::fits(self.program, &self.facts.ranges, &inst.op, ty) {
                    if neg {
                        self.b.ins().ineg(x)
                    } else {
                        self.b.ins().iabs(x)
                    }
                } else if f.width() == 32 {
                    // Only the minimum overflows: −x saturates once MIN is raised to
                    // MIN + 1, and |MIN| is 2^31 as a u32, which an unsigned minimum
                    // brings down to MAX.
                    if neg {
                        let above_min = self.splat(i32::MIN as i64 + 1);
                        let x = self.b.ins().smax(x, above_min);
                        self.b.ins().ineg(x)
                    } else {
                        let r = self.b.ins().iabs(x);
                        let max = self.splat(i32::MAX as i64);
                        self.b.ins().umin(r, max)
                    }
                } else {
                    let r = if neg { self.b.ins().ineg(x) } else { self.b.ins().iabs(x) };
                    let max = self.splat(f.max_raw());
                    self.b.ins().smin(r, max)
                }
            }
            (UnaryOp::Sqrt, _) => {
                let (ta, tr) = (fixed(tyof(a)), fixed(ty));
                let e = 2 * tr.frac_bits as i64 - ta.frac_bits as i64;
                // Inline where the scaled radicand stays below 2^52; else the definition.
                let ra = self.facts.ranges[a];
                let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
                let vector = ra.within(i32s) && Range::of_type(ty).within(i32s);
                if (0..=31).contains(&e) && ra.hi.max(0) << e < 1i128 << 52 && vector {
                    self.sqrt_f64(x, tr, e)
                } else if (0..=31).contains(&e) && ta.width() as i64 + e <= 52 {
                    self.sqrt_inline(x, ta, tr, e)
                } else {
                    self.per_lane(self.helpers.unary, &[(x, tyof(a))], ty, 0)
                }
            }
            (_, Type::Bool) => unreachable!("verified: only not takes a bool"),
        }
    }

    /// A binary operation.
    fn binary(&mut self, v: Value, op: BinaryOp, a: Value, b: Value, vals: &Vals) -> ClValue {
        let inst = &self.program.insts[v];
        let ty = inst.ty;
        let arg = |x: Value| vals[x].expect("operands are lowered first");
        let tyof = |x: Value| self.program.ty(x);
        let (x, y) = (arg(a), arg(b));
        match op {
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::AddWrap | BinaryOp::SubWrap => {
                let fits = ranges::fits(self.program, &self.facts.ranges, &inst.op, ty);
                let operands = [self.facts.ranges[a], self.facts.ranges[b]];
                let uniform = [!self.facts.varying[a], !self.facts.varying[b]];
                self.add_sub(op, [x, y], fixed(ty), operands, uniform, fits)
            }
            BinaryOp::Mul | BinaryOp::MulWrap => {
                let (ta, tb) = (fixed(tyof(a)), fixed(tyof(b)));
                let wide_unsigned = |t: Fixed| !t.signed && t.width() == 32;
                if wide_unsigned(ta) && wide_unsigned(tb) {
                    self.per_lane(
                        self.helpers.binary,
                        &[(x, tyof(a)), (y, tyof(b))],
                        ty,
                        crate::helpers::op_code(op),
                    )
                } else {
                    self.mul(v, a, b, x, y, vals)
                }
            }
            BinaryOp::Div => {
                let (ta, tb, tr) = (fixed(tyof(a)), fixed(tyof(b)), fixed(ty));
                let e = tb.frac_bits as i64 + tr.frac_bits as i64 - ta.frac_bits as i64;
                // Inline where the scaled dividend fits 63 bits; else the definition.
                if divides_in_f64(self.program, &self.facts.ranges, v) {
                    self.div_f64(v, a, b, x, y, e)
                } else if (0..=31).contains(&e) && ta.width() as i64 + e <= 62 {
                    self.div_inline(v, a, b, x, y, e)
                } else {
                    let args = [(x, tyof(a)), (y, tyof(b))];
                    self.per_lane(self.helpers.binary, &args, ty, crate::helpers::op_code(op))
                }
            }
            // A clamp its division did: the operand that is not the bound.
            BinaryOp::Min | BinaryOp::Max if self.clamps_done[v] => {
                if matches!(self.program.insts[a].op, Op::Const(_)) {
                    y
                } else {
                    x
                }
            }
            BinaryOp::Min | BinaryOp::Max => {
                let f = fixed(ty);
                match (op, f.signed) {
                    (BinaryOp::Min, true) => self.b.ins().smin(x, y),
                    (BinaryOp::Min, false) => self.b.ins().umin(x, y),
                    (_, true) => self.b.ins().smax(x, y),
                    (_, false) => self.b.ins().umax(x, y),
                }
            }
            BinaryOp::And => self.b.ins().band(x, y),
            BinaryOp::Or => self.b.ins().bor(x, y),
            BinaryOp::Xor => self.b.ins().bxor(x, y),
        }
    }

    /// `select(c, a, b)`: a blend, a mask where an arm is zero, a bit test where the
    /// condition tests one bit.
    fn select(&mut self, c: Value, a: Value, b: Value, vals: &Vals) -> ClValue {
        let arg = |x: Value| vals[x].expect("operands are lowered first");
        let zero = |v: Value| self.program.insts[v].op == Op::Const(0);
        // A select on one bit of a value (a hash's bits choosing a gradient): the bit
        // shifted to each lane's top, which is all `blendvps` reads, instead of a
        // mask, a compare and a blend.
        if let Some((x, bit, inverted)) = self.bit_test(c, vals).filter(|_| !zero(a) && !zero(b)) {
            let top = self.shifted_left(x, 31 - bit);
            let (yes, no) = if inverted { (b, a) } else { (a, b) };
            return self.b.ins().blendv(top, arg(yes), arg(no));
        }
        let (mask, yes, no) = match self.program.insts[c].op {
            // x86 compares for equality in one instruction and needs a second to
            // negate it: select on `p == q` with the arms swapped instead. (The `ne`
            // itself is then dead unless something else reads it.)
            Op::Cmp(CmpOp::Ne, p, q) if vals[p].is_some() && vals[q].is_some() => {
                (self.b.ins().icmp(IntCC::Equal, arg(p), arg(q)), b, a)
            }
            _ => (arg(c), a, b),
        };
        // An arm that is zero makes the select a mask: one `pand` or `pandn`.
        if zero(no) {
            self.b.ins().band(mask, arg(yes))
        } else if zero(yes) {
            self.b.ins().band_not(arg(no), mask)
        } else {
            self.b.ins().bitselect(mask, arg(yes), arg(no))
        }
    }
}
