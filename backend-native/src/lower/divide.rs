//! Quotients and roots: in `f64` vectors where the correctly rounded result floors to the
//! exact one, else per lane.

use super::*;

impl Lowering<'_, '_> {
    /// `div`: floor((a << e) / b), saturated, with the definition's results for a zero
    /// divisor. Only the division itself runs lane by lane (`idiv`); the rounding, the
    /// saturation and the zero divisor are vector code. Rounding down is a truncating
    /// division of an adjusted dividend: where the signs differ, floor(n / d) is
    /// trunc((n + sgn(d) − d) / d).
    pub(super) fn div_inline(
        &mut self,
        v: Value,
        a: Value,
        b: Value,
        x: ClValue,
        y: ClValue,
        e: i64,
    ) -> ClValue {
        let (ta, tb, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(b)), fixed(self.program.ty(v)));
        let (ra, rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let maybe_zero = rb.contains(0);
        let (zero, one) = (self.splat64(0), self.splat64(1));
        let halves: Vec<ClValue> = [false, true]
            .iter()
            .map(|&high| {
                let n = self.widen(x, ta, high);
                let n = if e > 0 { self.b.ins().ishl_imm_u(n, e) } else { n };
                // A zero divisor divides by 1 instead: where the range allows zero, its
                // result is the definition's (`by_zero`, below); where it does not, a lane
                // whose value a jump left unspecified (`skips::Known::Any`) may still hold
                // zero, and `idiv` must not trap on it.
                let d = self.widen(y, tb, high);
                let dz = self.b.ins().icmp(IntCC::Equal, d, zero);
                let d = self.b.ins().bitselect(dz, one, d);
                let negative = self.b.ins().icmp(IntCC::SignedLessThan, d, zero);
                let sign = self.b.ins().bor(negative, one);
                let adjust = self.b.ins().isub(sign, d);
                let signs = self.b.ins().bxor(n, d);
                let differ = self.b.ins().icmp(IntCC::SignedLessThan, signs, zero);
                let adjust = self.b.ins().band(differ, adjust);
                let n = self.b.ins().iadd(n, adjust);
                let mut q = zero;
                for lane in 0..2u8 {
                    let nl = self.b.ins().extractlane(n, lane);
                    let dl = self.b.ins().extractlane(d, lane);
                    let ql = self.b.ins().sdiv(nl, dl);
                    q = self.b.ins().insertlane(q, ql, lane);
                }
                let (min, max) = (tr.min_raw() as i128, tr.max_raw() as i128);
                let whole = Range::new(i64::MIN as i128 + 1, i64::MAX as i128);
                self.saturate64(q, q, whole, min - 1, max, min, max)
            })
            .collect();
        let q = self.narrow(halves[0], halves[1]);
        if maybe_zero {
            self.by_zero(q, x, y, ta, ra, tr)
        } else {
            q
        }
    }

    /// The four lanes of `v` (each within `i32`) as two `f64x2` halves: exact.
    pub(super) fn lanes_as_f64(&mut self, v: ClValue) -> [ClValue; 2] {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let low = self.b.ins().swiden_low(v);
        let low = self.b.ins().fcvt_from_sint(types::F64X2, low);
        let bytes = self.b.ins().bitcast(types::I8X16, flags, v);
        let mask: Vec<u8> = (8..16).chain(8..16).collect();
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let s = self.b.ins().shuffle(bytes, bytes, imm);
        let s = self.b.ins().bitcast(V, flags, s);
        let high = self.b.ins().swiden_low(s);
        let high = self.b.ins().fcvt_from_sint(types::F64X2, high);
        [low, high]
    }

    /// Two `f64x2` halves of integral values within `i32` as one `i32x4` (lanes of a NaN
    /// half are the caller's to replace).
    pub(super) fn f64_as_lanes(&mut self, halves: [ClValue; 2]) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let zero_bytes = self.b.func.dfg.constants.insert(ConstantData::from(vec![0u8; 16]));
        let [lo, hi] = halves.map(|h| {
            let t = self.b.ins().x86_cvtt2dq(types::I64X2, h);
            let z = self.b.ins().vconst(types::I64X2, zero_bytes);
            let n = self.b.ins().snarrow(t, z);
            self.b.ins().bitcast(types::I8X16, flags, n)
        });
        // Lanes 0–1 of each half: punpcklqdq.
        let mask: Vec<u8> = (0..8).chain(16..24).collect();
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let q = self.b.ins().shuffle(lo, hi, imm);
        self.b.ins().bitcast(V, flags, q)
    }

    /// A splatted `f64` constant, built once, as [`Lowering::splat`] builds an `i32` one.
    pub(super) fn f64_splat(&mut self, c: f64) -> ClValue {
        if let Some(&s) = self.splats_f64.get(&c.to_bits()) {
            return s;
        }
        let k = self.b.ins().f64const(c);
        let s = self.b.ins().splat(types::F64X2, k);
        self.splats_f64.insert(c.to_bits(), s);
        s
    }

    /// The larger of `q` and `bound` (not NaN) in each lane: one `maxpd`.
    pub(super) fn max_f64(&mut self, q: ClValue, bound: ClValue) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let under = self.b.ins().fcmp(FloatCC::LessThan, q, bound);
        let under = self.b.ins().bitcast(types::F64X2, flags, under);
        self.b.ins().bitselect(under, bound, q)
    }

    /// `q` where `q <= max` (and `q >= min`, where given), else the bound: lanes of `f64`.
    /// Each bound is one `minpd` or `maxpd` (the pattern Cranelift matches: `x < y ? x : y`
    /// with the comparison's operands in that order); a NaN lane (a zero divisor's, which
    /// the caller replaces) stays NaN.
    pub(super) fn clamp_f64(&mut self, q: ClValue, min: Option<f64>, max: f64) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let max = self.f64_splat(max);
        let over = self.b.ins().fcmp(FloatCC::LessThan, max, q);
        let over = self.b.ins().bitcast(types::F64X2, flags, over);
        let mut q = self.b.ins().bitselect(over, max, q);
        if let Some(min) = min {
            let min = self.f64_splat(min);
            q = self.max_f64(q, min);
        }
        q
    }

    /// `div` in vector `f64` arithmetic, exact where the scaled dividend `n = a·2^e` and the
    /// divisor are integers below 2^53 in magnitude (the caller checks the ranges): both
    /// convert exactly, and the correctly rounded quotient never crosses an integer, so
    /// its floor is floor(n / d). (Were fl(n/d) to round up to the next integer m + 1, the
    /// gap 1 − frac(n/d) ≥ 1/|d| would be at most half an ulp, |n/d|·2^−53, so |n| ≥ 2^53;
    /// likewise downwards.) Round-to-nearest is the mode Rust code runs in.
    /// An `f64` division's divisor `b` (lowered `y`) as two `f64x2` halves. A divisor that
    /// may be zero but never negative is raised to at least 2^−64: a zero one then gives
    /// n·2^64, past either bound for any nonzero n, and 0 for n = 0, which is the
    /// definition's result for it once saturated; other divisors are integers, unchanged
    /// (one `maxpd`).
    pub(super) fn divisor_f64(&mut self, b: Value, y: ClValue) -> [ClValue; 2] {
        let rb = self.facts.ranges[b];
        let d = self.lanes_as_f64(y);
        if rb.contains(0) && rb.lo >= 0 {
            let t = self.f64_splat(f64::powi(2.0, -64));
            [self.max_f64(d[0], t), self.max_f64(d[1], t)]
        } else {
            d
        }
    }

    pub(super) fn div_f64(
        &mut self,
        v: Value,
        a: Value,
        b: Value,
        x: ClValue,
        y: ClValue,
        e: i64,
    ) -> ClValue {
        let (ta, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(v)));
        let (ra, rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let scale = self.f64_splat((1u64 << e) as f64);
        let n = self.lanes_as_f64(x);
        let d = match self.prepared_divisor.take() {
            Some(d) => d,
            None => self.divisor_f64(b, y),
        };
        let tiny = rb.contains(0) && rb.lo >= 0;
        let clamp = self.clamped_divs.get(&v).copied();
        let halves = [0, 1].map(|h| {
            let n = if e > 0 { self.b.ins().fmul(n[h], scale) } else { n[h] };
            let q = self.b.ins().fdiv(n, d[h]);
            match clamp {
                // Clamped first and then rounded, the same integer (the bounds are
                // integers and the floor is monotonic); from 0 up, the conversion's
                // truncation is the floor.
                Some(c) => {
                    let q = self.clamp_f64(q, Some(c.lo as f64), c.hi as f64);
                    if c.lo >= 0 {
                        q
                    } else {
                        self.b.ins().floor(q)
                    }
                }
                None => {
                    let q = self.b.ins().floor(q);
                    // Saturate (a zero divisor's infinities and NaNs are replaced below).
                    self.clamp_f64(q, Some(tr.min_raw() as f64), tr.max_raw() as f64)
                }
            }
        });
        let q = self.f64_as_lanes(halves);
        if rb.contains(0) && !tiny {
            self.by_zero(q, x, y, ta, ra, tr)
        } else {
            q
        }
    }

    /// `sqrt` in vector `f64` arithmetic, exact where the scaled radicand `n = a·2^e` is
    /// below 2^52 (the caller checks): `n` converts exactly, and the correctly rounded
    /// root of an integer below 2^52 never rounds up to the next integer m (the gap
    /// m − √(m² − 1) > 1/(2m) > 2^−27 exceeds half an ulp of m < 2^26), nor down past one
    /// (m² is exact), so its floor is isqrt(n).
    pub(super) fn sqrt_f64(&mut self, x: ClValue, tr: Fixed, e: i64) -> ClValue {
        let z = self.splat(0);
        let x = self.b.ins().smax(x, z);
        let scale = self.f64_splat((1u64 << e) as f64);
        let n = self.lanes_as_f64(x);
        let halves = [0, 1].map(|h| {
            let n = if e > 0 { self.b.ins().fmul(n[h], scale) } else { n[h] };
            let r = self.b.ins().sqrt(n);
            // Never negative, so the conversion's truncation is the floor (and the bound
            // is an integer, so clamping first gives the same one).
            self.clamp_f64(r, None, tr.max_raw() as f64)
        });
        self.f64_as_lanes(halves)
    }

    /// `q` where the divisor `y` is nonzero; where it is zero, the definition's result for
    /// `x / 0`: the maximum for x > 0, the minimum for x < 0, 0 for 0.
    pub(super) fn by_zero(
        &mut self,
        q: ClValue,
        x: ClValue,
        y: ClValue,
        ta: Fixed,
        ra: Range,
        tr: Fixed,
    ) -> ClValue {
        let z = self.splat(0);
        let dz = self.b.ins().icmp(IntCC::Equal, y, z);
        let max = self.splat(tr.max_raw());
        let by_zero = if ta.signed && ra.lo < 0 {
            let neg = self.b.ins().icmp(IntCC::SignedLessThan, x, z);
            let min = self.splat(tr.min_raw());
            self.b.ins().bitselect(neg, min, z)
        } else {
            z
        };
        let pos = if ta.signed {
            self.b.ins().icmp(IntCC::SignedGreaterThan, x, z)
        } else {
            self.b.ins().icmp(IntCC::NotEqual, x, z)
        };
        let by_zero = self.b.ins().bitselect(pos, max, by_zero);
        self.b.ins().bitselect(dz, by_zero, q)
    }

    /// `sqrt` lane by lane in scalar code: isqrt(a << e), saturated; 0 where a ≤ 0. The root
    /// of an integer below 2^52 is taken in f64 (correctly rounded, so within one of the
    /// integer root) and then made exact by integer comparison: the bits are the
    /// definition's, and no call spills the vector registers.
    pub(super) fn sqrt_inline(&mut self, x: ClValue, ta: Fixed, tr: Fixed, e: i64) -> ClValue {
        let mut out = self.splat(0);
        for lane in 0..4u8 {
            let l = self.b.ins().extractlane(x, lane);
            let a = if ta.signed {
                self.b.ins().sextend(types::I64, l)
            } else {
                self.b.ins().uextend(types::I64, l)
            };
            let zero = self.b.ins().iconst(types::I64, 0);
            let positive = self.b.ins().icmp(IntCC::SignedGreaterThan, a, zero);
            let a = self.b.ins().select(positive, a, zero);
            let n = self.b.ins().ishl_imm_u(a, e);
            let nf = self.b.ins().fcvt_from_sint(types::F64, n);
            let rf = self.b.ins().sqrt(nf);
            let r = self.b.ins().fcvt_to_sint_sat(types::I64, rf);
            // r is within one of isqrt(n): step down if r² > n, up if (r + 1)² ≤ n.
            let rr = self.b.ins().imul(r, r);
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, rr, n);
            let down = self.b.ins().uextend(types::I64, over);
            let r = self.b.ins().isub(r, down);
            let r1 = self.b.ins().iadd_imm_u(r, 1);
            let rr1 = self.b.ins().imul(r1, r1);
            let under = self.b.ins().icmp(IntCC::SignedLessThanOrEqual, rr1, n);
            let r = self.b.ins().select(under, r1, r);
            let max = self.b.ins().iconst(types::I64, tr.max_raw());
            let r = self.b.ins().smin(r, max);
            let r = self.b.ins().ireduce(types::I32, r);
            out = self.b.ins().insertlane(out, r, lane);
        }
        out
    }

    /// Calls a helper lane by lane: `f(a, b, ta, tb, tr, op)` or `f(a, ta, tr, op)`.
    pub(super) fn per_lane(&mut self, f: FuncRef, args: &[(ClValue, Type)], tr: Type, op: i64) -> ClValue {
        let mut out = self.splat(0);
        for lane in 0..4u8 {
            let mut call_args = Vec::new();
            for &(v, t) in args {
                let x = self.b.ins().extractlane(v, lane);
                let wide = match t {
                    Type::Fixed(f) if !f.signed => self.b.ins().uextend(types::I64, x),
                    _ => self.b.ins().sextend(types::I64, x),
                };
                call_args.push(wide);
            }
            for &(_, t) in args {
                call_args.push(self.b.ins().iconst(types::I64, pack(t)));
            }
            call_args.push(self.b.ins().iconst(types::I64, pack(tr)));
            call_args.push(self.b.ins().iconst(types::I64, op));
            let call = self.b.ins().call(f, &call_args);
            let r = self.b.inst_results(call)[0];
            let r = self.b.ins().ireduce(types::I32, r);
            out = self.b.ins().insertlane(out, r, lane);
        }
        out
    }
}

/// Whether `div` `v` runs in vector `f64` arithmetic: where its operands and the scaled
/// dividend (below 2^53) make that exact (see `Lowering::div_f64`).
pub(super) fn divides_in_f64(program: &Program, ranges: &Ranges, v: Value) -> bool {
    let Op::Binary(BinaryOp::Div, a, b) = program.insts[v].op else { return false };
    let (ta, tb, tr) = (fixed(program.ty(a)), fixed(program.ty(b)), fixed(program.ty(v)));
    let e = tb.frac_bits as i64 + tr.frac_bits as i64 - ta.frac_bits as i64;
    let (ra, rb) = (ranges[a], ranges[b]);
    let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
    let magnitude = ra.lo.abs().max(ra.hi.abs());
    (0..=31).contains(&e)
        && ra.within(i32s)
        && rb.within(i32s)
        && Range::of_type(program.ty(v)).within(i32s)
        && magnitude << e < 1i128 << 53
}

/// The `f64` divisions whose quotient only a clamp to constant bounds reads, a minimum and
/// a maximum in either order (an antialiased wave's ramp, clamped to [0, 1]), and those
/// minima and maxima. Clamped before it is rounded and converted, the quotient needs no
/// floor where the lower bound is at least 0 (truncation is the floor there), and no
/// clamps to the type's bounds and then to the constants. Not where a zero divisor's
/// results are patched in after the conversion, nor where a jump lands between the
/// division and its clamp (the values arriving there are the unclamped ones).
pub(super) fn clamped_divisions(
    program: &Program,
    ranges: &Ranges,
    landings: &[usize],
) -> (HashMap<Value, ClampedDiv>, SecondaryMap<Value, bool>) {
    // Each value's only reader, where it has exactly one (an output counts as a reader).
    let mut readers: SecondaryMap<Value, u32> = SecondaryMap::with_default(0);
    let mut reader: SecondaryMap<Value, Option<Value>> = SecondaryMap::with_default(None);
    for (k, inst) in program.insts.iter() {
        for a in inst.op.args() {
            readers[a] += 1;
            reader[a] = Some(k);
        }
    }
    for o in &program.outputs {
        readers[o.value] += 2;
    }
    let sole = |v: Value| (readers[v] == 1).then(|| reader[v]).flatten();
    // `k` as a bound applied to `v`: the minimum or maximum and its constant.
    let bound = |k: Value, v: Value| match program.insts[k].op {
        Op::Binary(op @ (BinaryOp::Min | BinaryOp::Max), a, b) if program.ty(a) == program.ty(b) => {
            let other = if a == v { b } else { a };
            match program.insts[other].op {
                Op::Const(c) if other != v => Some((op, c as i128)),
                _ => None,
            }
        }
        _ => None,
    };
    let mut divs = HashMap::new();
    let mut done = SecondaryMap::with_default(false);
    for (v, inst) in program.insts.iter() {
        let Op::Binary(BinaryOp::Div, _, b) = inst.op else { continue };
        if !divides_in_f64(program, ranges, v) {
            continue;
        }
        let rb = ranges[b];
        if rb.contains(0) && rb.lo < 0 {
            continue;
        }
        let Some(first) = sole(v) else { continue };
        let Some((op1, c1)) = bound(first, v) else { continue };
        let Some(second) = sole(first) else { continue };
        let Some((op2, c2)) = bound(second, first) else { continue };
        let (lo, hi) = match (op1, op2) {
            (BinaryOp::Max, BinaryOp::Min) => (c1, c2),
            (BinaryOp::Min, BinaryOp::Max) => (c2, c1),
            _ => continue,
        };
        let tr = fixed(inst.ty);
        let (lo, hi) = (lo.max(tr.min_raw() as i128), hi.min(tr.max_raw() as i128));
        if lo > hi || landings.iter().any(|&q| v.index() < q && q <= second.index()) {
            continue;
        }
        divs.insert(v, ClampedDiv { lo, hi });
        done[first] = true;
        done[second] = true;
    }
    (divs, done)
}
