//! Sums, differences and products: the ranges choose the machine arithmetic, and only the
//! saturation bounds a result can pass are checked.

use super::*;

impl Lowering<'_, '_> {
    /// `add`, `sub` and their wrapping forms. A saturating 32-bit signed sum needs an
    /// overflow test and a blend in general (seven instructions); where one operand is
    /// uniform or never changes sign, the other is clamped first to where the exact result
    /// fits, and the plain sum or difference is then exact or the saturated value (three).
    pub(super) fn add_sub(
        &mut self,
        op: BinaryOp,
        operands: [ClValue; 2],
        t: Fixed,
        ranges: [Range; 2],
        uniform: [bool; 2],
        fits: bool,
    ) -> ClValue {
        let [a, b] = operands;
        let [ra, rb] = ranges;
        let add = matches!(op, BinaryOp::Add | BinaryOp::AddWrap);
        let plain = |l: &mut Self, a: ClValue, b: ClValue| l.sum_or_difference(add, a, b);
        if fits {
            // The exact result is in range: nothing to saturate or wrap.
            return plain(self, a, b);
        }
        if matches!(op, BinaryOp::AddWrap | BinaryOp::SubWrap) {
            let r = plain(self, a, b);
            return self.wrap(r, t);
        }
        if t.signed && t.width() == 32 && !(add && ra.lo >= 0 && rb.lo >= 0) {
            if let Some(r) = self.add_sub_clamped(add, operands, ranges, uniform) {
                return r;
            }
        }
        let r = plain(self, a, b);
        let w = t.width();
        match (t.signed, w) {
            (true, 32) if add && ra.lo >= 0 && rb.lo >= 0 => {
                // Both nonnegative: the sum is exact as a u32, and only the maximum can bind.
                let max = self.splat(i32::MAX as i64);
                self.b.ins().umin(r, max)
            }
            (true, 32) => {
                // Overflow where the operands' signs make it possible and the result's sign
                // is wrong; the saturated value has the first operand's sign.
                let x1 = self.b.ins().bxor(a, r);
                // A doubling overflows exactly where the sign changes.
                let both = if add && a == b {
                    x1
                } else {
                    let x2 = if add { self.b.ins().bxor(b, r) } else { self.b.ins().bxor(a, b) };
                    self.b.ins().band(x1, x2)
                };
                // Overflow is the top bit of `both`, which is what `blendvps` reads.
                let sign = self.b.ins().sshr_imm_u(a, 31);
                let max = self.splat(i32::MAX as i64);
                let sat = self.b.ins().bxor(sign, max);
                self.b.ins().blendv(both, sat, r)
            }
            (true, _) => self.clamp(r, Fixed::DEFAULT, t.min_raw() as i128, t.max_raw() as i128),
            (false, 32) => {
                if add {
                    let carry = self.b.ins().icmp(IntCC::UnsignedLessThan, r, a);
                    self.b.ins().bor(r, carry)
                } else {
                    let borrow = self.b.ins().icmp(IntCC::UnsignedLessThan, a, b);
                    self.b.ins().band_not(r, borrow)
                }
            }
            (false, _) => {
                if add {
                    let m = self.splat(t.max_raw());
                    self.b.ins().umin(r, m)
                } else {
                    let z = self.splat(0);
                    self.b.ins().smax(r, z)
                }
            }
        }
    }

    /// A saturating `i32` sum or difference `a ± b` as a clamp and a plain `iadd` or `isub`,
    /// where the bounds for the clamp are uniform or one instruction away: the operand
    /// clamped is the one the other bounds. With `MIN`/`MAX` the `i32` limits:
    /// - `a + b`, `b` uniform: `a` into [MIN − min(b, 0), MAX − max(b, 0)] (both bounds
    ///   computed before the loop); `b ≥ 0`: `a ≤ MAX − b`; `b ≤ 0`: `a ≥ MIN − b`;
    ///   and the same with the operands' roles exchanged;
    /// - `a − b`, `b` uniform: `a` into [MIN + max(b, 0), MAX + min(b, 0)]; `b ≥ 0`:
    ///   `a ≥ MIN + b`; `b ≤ 0`: `a ≤ MAX + b`;
    /// - `a − b`, `a` uniform: `b` into [max(a, −1) − MAX, min(a, −1) − MIN]; `a ≥ 0`:
    ///   `b ≥ a − MAX`; `a ≤ −1`: `b ≤ a − MIN`.
    ///
    /// None of the bounds overflows, and at a bound the result is exactly the limit it
    /// saturates to, so the clamped operation gives the saturated result everywhere.
    pub(super) fn add_sub_clamped(
        &mut self,
        add: bool,
        operands: [ClValue; 2],
        ranges: [Range; 2],
        uniform: [bool; 2],
    ) -> Option<ClValue> {
        let (min, max) = (i32::MIN as i64, i32::MAX as i64);
        // Which operand to clamp (0 or 1), and by what the other operand (`o`) allows.
        enum Bound {
            /// Both bounds, from a uniform `o`.
            Uniform,
            /// One bound, `o` never negative or never positive.
            Signed(bool),
        }
        let sign = |r: Range| {
            if r.lo >= 0 {
                Some(true)
            } else if r.hi <= 0 {
                Some(false)
            } else {
                None
            }
        };
        let by = |k: usize| {
            if uniform[k] {
                Some(Bound::Uniform)
            } else {
                sign(ranges[k]).map(Bound::Signed)
            }
        };
        // In a sum either operand may bound the other; in a difference the subtrahend bounds
        // the minuend, or the minuend the subtrahend.
        let (clamped, bound) = match (by(1), by(0)) {
            (Some(b), _) => (0, b),
            (None, Some(b)) => (1, b),
            (None, None) => return None,
        };
        let (x, o) = (operands[clamped], operands[1 - clamped]);
        let case = u8::from(add) * 2 + clamped as u8;
        let cached = matches!(bound, Bound::Uniform).then(|| self.bounds.get(&(o, case)).copied()).flatten();
        let zero = self.splat(0);
        let (lo, hi) = if let Some(bounds) = cached {
            bounds
        } else if add || clamped == 0 {
            // x + o (either order) or x − o: each limit moved against the part of o that
            // pushes the result towards it.
            let apply = |l: &mut Self, limit: ClValue, part: ClValue| l.sum_or_difference(!add, limit, part);
            match bound {
                Bound::Uniform => {
                    let (neg, pos) = (self.b.ins().smin(o, zero), self.b.ins().smax(o, zero));
                    let (mn, mx) = (self.splat(min), self.splat(max));
                    let (towards_min, towards_max) = if add { (neg, pos) } else { (pos, neg) };
                    (Some(apply(self, mn, towards_min)), Some(apply(self, mx, towards_max)))
                }
                // Adding a nonnegative o or subtracting a nonpositive one: only MAX binds.
                Bound::Signed(nonnegative) if nonnegative == add => {
                    let mx = self.splat(max);
                    (None, Some(apply(self, mx, o)))
                }
                Bound::Signed(_) => {
                    let mn = self.splat(min);
                    (Some(apply(self, mn, o)), None)
                }
            }
        } else {
            // o − x.
            let minus_one = self.splat(-1);
            match bound {
                Bound::Uniform => {
                    let (mn, mx) = (self.splat(min), self.splat(max));
                    let up = self.b.ins().smax(o, minus_one);
                    let down = self.b.ins().smin(o, minus_one);
                    (Some(self.b.ins().isub(up, mx)), Some(self.b.ins().isub(down, mn)))
                }
                Bound::Signed(true) => {
                    let mx = self.splat(max);
                    (Some(self.b.ins().isub(o, mx)), None)
                }
                // o ≤ −1: o − x never exceeds MAX (o = 0 would, for x = MIN).
                Bound::Signed(false) if ranges[0].hi <= -1 => {
                    let mn = self.splat(min);
                    (None, Some(self.b.ins().isub(o, mn)))
                }
                Bound::Signed(false) => return None,
            }
        };
        if matches!(bound, Bound::Uniform) {
            self.bounds.insert((o, case), (lo, hi));
        }
        let mut x = x;
        if let Some(lo) = lo {
            x = self.b.ins().smax(x, lo);
        }
        if let Some(hi) = hi {
            x = self.b.ins().smin(x, hi);
        }
        let (a, b) = if clamped == 0 { (x, o) } else { (o, x) };
        Some(self.sum_or_difference(add, a, b))
    }

    /// `a + b` or `a − b`, wrapping.
    pub(super) fn sum_or_difference(&mut self, add: bool, a: ClValue, b: ClValue) -> ClValue {
        if add {
            self.b.ins().iadd(a, b)
        } else {
            self.b.ins().isub(a, b)
        }
    }

    /// A 64-bit lane vector from two lanes of `v`: signed or zero extension by `t`.
    pub(super) fn widen(&mut self, v: ClValue, t: Fixed, high: bool) -> ClValue {
        match (t.signed, high) {
            (true, false) => self.b.ins().swiden_low(v),
            (true, true) => self.b.ins().swiden_high(v),
            (false, false) => self.b.ins().uwiden_low(v),
            (false, true) => self.b.ins().uwiden_high(v),
        }
    }

    /// The exact 64-bit products of the low and the high pairs of lanes of `x` and `y`.
    pub(super) fn products64(&mut self, x: ClValue, y: ClValue, ta: Fixed, tb: Fixed) -> [ClValue; 2] {
        [false, true].map(|high| {
            let (x, y) = (self.widen(x, ta, high), self.widen(y, tb, high));
            self.b.ins().imul(x, y)
        })
    }

    /// Joins the low halves of the 64-bit lanes of `lo` and `hi` into one `i32x4`.
    pub(super) fn narrow(&mut self, lo: ClValue, hi: ClValue) -> ClValue {
        self.join(lo, hi, 0)
    }

    /// Joins the 32-bit halves at byte `at` (0: low, 4: high) of the 64-bit lanes of `lo`
    /// and `hi` into one `i32x4` (one `shufps`).
    pub(super) fn join(&mut self, lo: ClValue, hi: ClValue, at: u8) -> ClValue {
        let flags = MemFlagsData::new().with_endianness(Endianness::Little);
        let a = self.b.ins().bitcast(types::I8X16, flags, lo);
        let c = self.b.ins().bitcast(types::I8X16, flags, hi);
        let mut mask = Vec::with_capacity(16);
        for base in [0u8, 8, 16, 24] {
            mask.extend(base + at..base + at + 4);
        }
        let imm = self.b.func.dfg.immediates.push(ConstantData::from(mask));
        let s = self.b.ins().shuffle(a, c, imm);
        self.b.ins().bitcast(V, flags, s)
    }

    /// A product, rounded down to the result's fraction bits (`k` of them dropped, or `-k`
    /// added), saturated or wrapped. The operands' ranges choose the machine arithmetic:
    /// a product that fits 32 bits is one `pmulld`; otherwise each pair of lanes is
    /// multiplied exactly in 64 bits (`pmuldq`), and only the bounds the product can pass
    /// are checked.
    pub(super) fn mul(
        &mut self,
        v: Value,
        a: Value,
        b: Value,
        x: ClValue,
        y: ClValue,
        vals: &Vals,
    ) -> ClValue {
        let Op::Binary(op, ..) = self.program.insts[v].op else { unreachable!("a product") };
        let (ta, tb, tr) = (fixed(self.program.ty(a)), fixed(self.program.ty(b)), fixed(self.program.ty(v)));
        let k = ta.frac_bits as i64 + tb.frac_bits as i64 - tr.frac_bits as i64;
        let (ra, rb) = (self.facts.ranges[a], self.facts.ranges[b]);
        let fits = ranges::fits(self.program, &self.facts.ranges, &self.program.insts[v].op, Type::Fixed(tr));
        let wrap = op == BinaryOp::MulWrap;
        // A factor that is a constant power of two, 2^m: the product, rounded, is the other
        // factor shifted by m − k (a scale by 2 or 4, a halving).
        let power = |v: Value| match self.program.insts[v].op {
            Op::Const(c) if c > 0 && c & (c - 1) == 0 => Some(c.trailing_zeros() as i64),
            _ => None,
        };
        let scaled = power(b).map(|m| (m, x, ta, ra)).or_else(|| power(a).map(|m| (m, y, tb, rb)));
        if let Some((m, other, t, r)) = scaled {
            let s = m - k;
            if (0..32).contains(&s) {
                let shifted = self.b.ins().ishl_imm_u(other, s);
                return if fits {
                    shifted
                } else if wrap {
                    self.wrap(shifted, tr)
                } else {
                    // Values past [lo, hi] overflow the shift: they saturate.
                    let lo = -((-(tr.min_raw() as i128)) >> s);
                    let hi = (tr.max_raw() as i128) >> s;
                    self.saturate_shifted(other, shifted, r, lo, hi, tr)
                };
            }
            if (1..32).contains(&-s) {
                let q = if t.signed {
                    self.b.ins().sshr_imm_u(other, -s)
                } else {
                    self.b.ins().ushr_imm_u(other, -s)
                };
                return self.finish_product(q, r.shifted_right(-s as u32), tr, fits, wrap);
            }
        }
        let p = Product { ta, tb, tr, k, fits, wrap };
        self.mul_scaled((a, b), (x, y), (ra, rb), p, vals)
    }

    /// A product with no power-of-two factor: operands that are multiples of a power of
    /// two divided by it first, then the narrowest machine product that is exact.
    fn mul_scaled(
        &mut self,
        (a, b): (Value, Value),
        (x, y): (ClValue, ClValue),
        (mut ra, mut rb): (Range, Range),
        p: Product,
        vals: &Vals,
    ) -> ClValue {
        let Product { ta, tb, tr, mut k, fits, wrap } = p;
        let (mut x, mut y) = (x, y);
        // An operand that is a multiple of 2^n (a floor, a shifted value) is divided by it
        // first, exactly, and the product needs n fewer bits: `floor(x) * d` becomes one
        // 32-bit multiply.
        let (mut shift_a, mut shift_b) = (0i64, 0i64);
        if k > 0 {
            for (operand, v, t, r, z, shift) in [
                (a, &mut x, ta, &mut ra, self.facts.low_zeros[a], &mut shift_a),
                (b, &mut y, tb, &mut rb, self.facts.low_zeros[b], &mut shift_b),
            ] {
                let n = (z as i64).min(k).min(31);
                *shift = n;
                if n > 0 {
                    *v = match self.scaled_up(operand, vals) {
                        // A conversion that only appended the n zero bits: its operand.
                        Some((src, d)) if d == n => src,
                        _ if t.signed => self.b.ins().sshr_imm_u(*v, n),
                        _ => self.b.ins().ushr_imm_u(*v, n),
                    };
                    *r = r.shifted_right(n as u32);
                    k -= n;
                }
            }
            // A square's factor divided once.
            if a == b && shift_a == shift_b {
                y = x;
            }
        }
        // A square stays a square only if both factors were divided alike.
        let product = ranges::product(ra, rb, a == b && shift_a == shift_b);

        // The low 32 bits of the product are the product modulo 2^32, whatever the operands.
        if k == 0 && (wrap || fits) {
            let p = self.b.ins().imul(x, y);
            return if fits { p } else { self.wrap(p, tr) };
        }
        if (0..=31).contains(&k) {
            let signed = product.within(Range::new(i32::MIN as i128, i32::MAX as i128));
            let unsigned = k > 0 && product.within(Range::new(0, u32::MAX as i128));
            if signed || unsigned {
                let p = self.b.ins().imul(x, y);
                let q = if signed { self.b.ins().sshr_imm_u(p, k) } else { self.b.ins().ushr_imm_u(p, k) };
                return self.finish_product(q, product.shifted_right(k as u32), tr, fits, wrap);
            }
        }

        // A weight in [0, 1] (x ≤ 2^k) times any 32-bit y: with y = yh·2^k + yl,
        // floor(x·y / 2^k) = x·yh + floor(x·yl / 2^k), both products exact in 32 bits
        // (|x·yh| ≤ 2^31, 0 ≤ x·yl < 2^32), and so is the sum, which lies between 0 and y.
        // Where y is uniform its halves are computed before the loop.
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        if (1..=16).contains(&k) {
            let weight = |r: Range| r.within(Range::new(0, 1i128 << k));
            let split = if weight(ra) && rb.within(i32s) {
                Some((x, y))
            } else if weight(rb) && ra.within(i32s) {
                Some((y, x))
            } else {
                None
            };
            if let Some((w, other)) = split {
                let yh = self.b.ins().sshr_imm_u(other, k);
                let mask = self.splat((1i64 << k) - 1);
                let yl = self.b.ins().band(other, mask);
                let hi = self.b.ins().imul(w, yh);
                let lo = self.b.ins().imul(w, yl);
                let lo = self.b.ins().ushr_imm_u(lo, k);
                let q = self.b.ins().iadd(hi, lo);
                return self.finish_product(q, product.shifted_right(k as u32), tr, fits, wrap);
            }
        }

        // Only the low 32 bits of floor(p / 2^k) wanted, and a factor with 32 − k bits to
        // spare: shifted left by 32 − k, the product's high halves are the result, picked
        // by one `shufps` instead of two 64-bit shifts and a `shufps`. A factor used in
        // several such products (a sine's x², in each step of its polynomial) is shifted
        // once.
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        if (wrap || fits) && (1..=32).contains(&k) {
            // The raised factor fits an i32 and the other 32 bits, so |p| < 2^63 still.
            let s = 32 - k;
            let room = |r: Range| Range::new(r.lo << s, r.hi << s).within(i32s);
            let raise = if room(ra) && ta.signed {
                Some((true, x))
            } else if room(rb) && tb.signed {
                Some((false, y))
            } else {
                None
            };
            if let Some((first, f)) = raise {
                let raised = self.shifted_left(f, s);
                let (x, y) = if first { (raised, y) } else { (x, raised) };
                let ps = self.products64(x, y, ta, tb);
                let r = self.join(ps[0], ps[1], 4);
                return if fits { r } else { self.wrap(r, tr) };
            }
        }

        let p = Product { k, ..p };
        self.mul_wide([(a, x, ra, shift_a), (b, y, rb, shift_b)], product, p, vals)
    }

    /// A product in 64-bit halves of the lanes: by a uniform factor on thresholds of the
    /// other, or saturated from the halves.
    fn mul_wide(
        &mut self,
        [(a, x, ra, shift_a), (b, y, rb, shift_b)]: [(Value, ClValue, Range, i64); 2],
        product: Range,
        p: Product,
        vals: &Vals,
    ) -> ClValue {
        let Product { ta, tb, tr, k, fits, wrap } = p;
        let (tmin, tmax) = (tr.min_raw() as i128, tr.max_raw() as i128);
        // Each pair of lanes multiplied exactly in 64 bits: at most one operand is a 32-bit
        // unsigned value, so |p| < 2^63.
        if !wrap && !fits && (1..=31).contains(&k) {
            let factors = [(a, x, ta, ra, shift_a), (b, y, tb, rb, shift_b)];
            if let Some(r) = self.by_uniform(factors, k, tr, product, vals) {
                return r;
            }
        }
        let ps = self.products64(x, y, ta, tb);
        if (1..=31).contains(&k) && !wrap && !fits && tr.signed && tr.width() == 32 {
            // Saturated to the i32 range on all four lanes at once: floor(p / 2^k) fits
            // exactly when p >> (31 + k), that is h >> (k − 1) for the products' high
            // halves h, is 0 or −1; past it the result has the product's sign. Two 32-bit
            // compares and one blend, instead of two 64-bit compares and blends per bound.
            let qs: Vec<ClValue> = ps.iter().map(|&p| self.b.ins().ushr_imm_u(p, k)).collect();
            let q = self.narrow(qs[0], qs[1]);
            let h = self.join(ps[0], ps[1], 4);
            let bound = 1i64 << (k - 1);
            return if product.lo >= 0 {
                // h ≥ 0: h >> (k − 1) is 0 below 2^(k−1).
                let c = self.splat(bound - 1);
                let over = self.b.ins().icmp(IntCC::SignedGreaterThan, h, c);
                let max = self.splat(i32::MAX as i64);
                self.b.ins().bitselect(over, max, q)
            } else if product.hi <= 0 {
                // h ≤ 0: h >> (k − 1) is −1 (or 0, for p = 0) from −2^(k−1) on.
                let c = self.splat(-bound);
                let under = self.b.ins().icmp(IntCC::SignedLessThan, h, c);
                let min = self.splat(i32::MIN as i64);
                self.b.ins().bitselect(under, min, q)
            } else {
                let t = self.b.ins().sshr_imm_u(h, k - 1);
                let sign = self.b.ins().sshr_imm_u(h, 31);
                let ok = self.b.ins().icmp(IntCC::Equal, t, sign);
                let max = self.splat(i32::MAX as i64);
                let sat = self.b.ins().bxor(sign, max);
                self.b.ins().bitselect(ok, q, sat)
            };
        }
        let halves: Vec<ClValue> = ps
            .into_iter()
            .map(|p| {
                if k >= 0 {
                    // Bits k.. of the product: a logical shift gives the low 32 of them
                    // exactly, and the bounds are compared on the product itself.
                    let q = if k <= 32 {
                        self.b.ins().ushr_imm_u(p, k)
                    } else {
                        self.b.ins().sshr_imm_u(p, k.min(63))
                    };
                    if wrap || fits {
                        return q;
                    }
                    // floor(p / 2^k) > max exactly when p > max·2^k + 2^k − 1.
                    let above = (tmax << k) + (1i128 << k) - 1;
                    let below = (tmin << k) - 1;
                    self.saturate64(p, q, product, below, above, tmin, tmax)
                } else {
                    let s = -k;
                    let shifted = self.b.ins().ishl_imm_u(p, s);
                    if wrap || fits {
                        return shifted;
                    }
                    // Products past [lo, hi] overflow the shift: they saturate.
                    let lo = -((-tmin) >> s);
                    let hi = tmax >> s;
                    self.saturate64(p, shifted, product, lo - 1, hi, tmin, tmax)
                }
            })
            .collect();
        let r = self.narrow(halves[0], halves[1]);
        if wrap && !fits {
            self.wrap(r, tr)
        } else {
            r
        }
    }

    /// A saturating product `floor(x·c / 2^k)`, `1 ≤ k ≤ 31`, of a varying `x` by a uniform
    /// `c`: the low 32 bits of the exact product, and the saturation decided on `x` itself
    /// by two thresholds that depend on `c` alone (computed once per call), one compare and
    /// one blend each, instead of the product's high halves gathered, shifted and compared
    /// (six instructions, one of them a shuffle). Each factor is given as (value, lowered
    /// factor, type, range, how far it was shifted right); `product` is their product's
    /// range. With the result's bounds `[min, max]`, `P = (max + 1)·2^k`, `N = −min·2^k`
    /// and `a = |c|`: for `c > 0` the result is `max` exactly where `x > ⌊(P − 1)/a⌋` and
    /// `min` where `x < −⌊N/a⌋`; for `c < 0`, `min` where `x > ⌊N/a⌋` and `max` where
    /// `x < −⌊(P − 1)/a⌋`; for `c = 0` it never saturates.
    pub(super) fn by_uniform(
        &mut self,
        factors: [(Value, ClValue, Fixed, Range, i64); 2],
        k: i64,
        tr: Fixed,
        product: Range,
        vals: &Vals,
    ) -> Option<ClValue> {
        let i32s = Range::new(i32::MIN as i128, i32::MAX as i128);
        let (tmin, tmax) = (tr.min_raw() as i128, tr.max_raw() as i128);
        if !Range::new(tmin, tmax).within(i32s) {
            return None;
        }
        let uniform = |v: Value| !self.facts.varying[v];
        let (c, x) = match (uniform(factors[0].0), uniform(factors[1].0)) {
            (true, false) => (factors[0], factors[1]),
            (false, true) => (factors[1], factors[0]),
            _ => return None,
        };
        let (cv, _, ct, rc, shift) = c;
        let (_, xl, _, rx, _) = x;
        if !rx.within(i32s) {
            return None;
        }
        let (p1, n) = (((tmax + 1) << k) - 1, (-tmin) << k);
        // Which checks the ranges leave: `x > above` needs a positive x, `x < below` a
        // negative one; where c's sign is known, each is one bound of the product.
        let (mut check_above, mut check_below) = (rx.hi > 0, rx.lo < 0);
        let (high, low) = (product.hi > p1, product.lo < -n);
        if rc.lo >= 0 {
            check_above &= high;
            check_below &= low;
        } else if rc.hi <= 0 {
            check_above &= low;
            check_below &= high;
        }
        let key = (cv, shift, k, tmin as i64, tmax as i64);
        let t = match self.thresholds.get(&key) {
            Some(&t) => t,
            None => {
                let t = match self.program.insts[cv].op {
                    Op::Const(raw) => self.thresholds_of_constant((raw as i128) >> shift, p1, n, tmin, tmax),
                    _ => {
                        let orig = vals[cv].expect("a uniform is lowered before the loop");
                        self.thresholds_at_entry(orig, ct.signed, shift, p1, n, tmin, tmax)
                    }
                };
                self.thresholds.insert(key, t);
                t
            }
        };
        let ps = self.products64(factors[0].1, factors[1].1, factors[0].2, factors[1].2);
        let qs: Vec<ClValue> = ps.iter().map(|&p| self.b.ins().ushr_imm_u(p, k)).collect();
        let mut out = self.narrow(qs[0], qs[1]);
        if let (true, Some((limit, value))) = (check_above, t.above) {
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, xl, limit);
            out = self.b.ins().bitselect(over, value, out);
        }
        if let (true, Some((limit, value))) = (check_below, t.below) {
            let under = self.b.ins().icmp(IntCC::SignedLessThan, xl, limit);
            out = self.b.ins().bitselect(under, value, out);
        }
        Some(out)
    }

    /// [`Thresholds`] for a constant factor `c` (shifted as the product uses it).
    pub(super) fn thresholds_of_constant(
        &mut self,
        c: i128,
        p1: i128,
        n: i128,
        tmin: i128,
        tmax: i128,
    ) -> Thresholds {
        let (lo, hi) = (i32::MIN as i128, i32::MAX as i128);
        let a = c.abs();
        let pair = |l: &mut Self, limit: i128, value: i128| {
            (limit.clamp(lo, hi) == limit).then(|| (l.splat(limit as i64), l.splat(value as i64)))
        };
        match c.signum() {
            1 => {
                let above = pair(self, p1 / a, tmax);
                let below = pair(self, -(n / a), tmin);
                Thresholds { above, below }
            }
            -1 => {
                let above = pair(self, n / a, tmin);
                let below = pair(self, -(p1 / a), tmax);
                Thresholds { above, below }
            }
            _ => Thresholds { above: None, below: None },
        }
    }

    /// [`Thresholds`] for a uniform factor computed at run time: scalar code on its first
    /// lane, inserted at the end of the entry block (it divides, which the hoisting pass
    /// leaves in place), once per call.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn thresholds_at_entry(
        &mut self,
        c: ClValue,
        signed: bool,
        shift: i64,
        p1: i128,
        n: i128,
        tmin: i128,
        tmax: i128,
    ) -> Thresholds {
        let jump = self.entry_jump.expect("products by uniforms are lowered in the loop");
        let mut cur = FuncCursor::new(self.b.func).at_inst(jump);
        let i64t = types::I64;
        let lane = cur.ins().extractlane(c, 0);
        let c = if signed { cur.ins().sextend(i64t, lane) } else { cur.ins().uextend(i64t, lane) };
        let c = match (shift, signed) {
            (0, _) => c,
            (s, true) => cur.ins().sshr_imm_u(c, s),
            (s, false) => cur.ins().ushr_imm_u(c, s),
        };
        let minus = cur.ins().ineg(c);
        let a = cur.ins().smax(c, minus);
        let one = cur.ins().iconst(i64t, 1);
        // A zero factor never saturates; 1 in its place keeps the divisions defined.
        let a = cur.ins().umax(a, one);
        let quotient = |cur: &mut FuncCursor, dividend: i128| {
            let d = cur.ins().iconst(i64t, dividend as i64);
            cur.ins().udiv(d, a)
        };
        let (qp, qn) = (quotient(&mut cur, p1), quotient(&mut cur, n));
        let zero = cur.ins().iconst(i64t, 0);
        let positive = cur.ins().icmp(IntCC::SignedGreaterThan, c, zero);
        let negative = cur.ins().icmp(IntCC::SignedLessThan, c, zero);
        let (lo, hi) = (cur.ins().iconst(i64t, i32::MIN as i64), cur.ins().iconst(i64t, i32::MAX as i64));
        // Past the i32 range a threshold is never crossed: at MAX (x > MAX) or MIN (x < MIN).
        let above = {
            let t = cur.ins().select(negative, qn, hi);
            let t = cur.ins().select(positive, qp, t);
            cur.ins().smin(t, hi)
        };
        let below = {
            let (nqn, nqp) = (cur.ins().ineg(qn), cur.ins().ineg(qp));
            let t = cur.ins().select(negative, nqp, lo);
            let t = cur.ins().select(positive, nqn, t);
            cur.ins().smax(t, lo)
        };
        let (vmin, vmax) = (cur.ins().iconst(i64t, tmin as i64), cur.ins().iconst(i64t, tmax as i64));
        let above_value = cur.ins().select(positive, vmax, vmin);
        let below_value = cur.ins().select(positive, vmin, vmax);
        let splat = |cur: &mut FuncCursor, v: ClValue| {
            let v = cur.ins().ireduce(types::I32, v);
            cur.ins().splat(V, v)
        };
        let above = Some((splat(&mut cur, above), splat(&mut cur, above_value)));
        let below = Some((splat(&mut cur, below), splat(&mut cur, below_value)));
        Thresholds { above, below }
    }

    /// Where `v` is a conversion that appends `d` zero bits to a value without saturating
    /// (`s15.16` to `s1.30`), that value, lowered, and `d`: `v` shifted right by `d`.
    pub(super) fn scaled_up(&self, v: Value, vals: &Vals) -> Option<(ClValue, i64)> {
        let op = &self.program.insts[v].op;
        let Op::Convert(src) = *op else { return None };
        let (Type::Fixed(f), Type::Fixed(r)) = (self.program.ty(src), self.program.ty(v)) else {
            return None;
        };
        let d = r.frac_bits as i64 - f.frac_bits as i64;
        let fits = ranges::fits(self.program, &self.facts.ranges, op, Type::Fixed(r));
        (d > 0 && fits).then_some(())?;
        vals[src].map(|s| (s, d))
    }

    /// A rounded product `q`, exact in 32 bits and known to lie in `known`, into `tr`: as is
    /// where it fits, else wrapped or saturated.
    pub(super) fn finish_product(
        &mut self,
        q: ClValue,
        known: Range,
        tr: Fixed,
        fits: bool,
        wrap: bool,
    ) -> ClValue {
        if fits {
            q
        } else if wrap {
            self.wrap(q, tr)
        } else {
            self.clamp_known(q, known, tr.min_raw() as i128, tr.max_raw() as i128)
        }
    }

    /// `q` where `below < p <= above`, else `max` (above) or `min` (at or below): 64-bit
    /// lanes, only the bounds the product's range can pass checked.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn saturate64(
        &mut self,
        p: ClValue,
        q: ClValue,
        product: Range,
        below: i128,
        above: i128,
        min: i128,
        max: i128,
    ) -> ClValue {
        let mut out = q;
        if product.hi > above {
            let h = self.splat64(above as i64);
            let over = self.b.ins().icmp(IntCC::SignedGreaterThan, p, h);
            let m = self.splat64(max as i64);
            out = self.b.ins().bitselect(over, m, out);
        }
        if product.lo <= below {
            let l = self.splat64(below as i64 + 1);
            let under = self.b.ins().icmp(IntCC::SignedLessThan, p, l);
            let m = self.splat64(min as i64);
            out = self.b.ins().bitselect(under, m, out);
        }
        out
    }
}

/// A product being lowered: the operands' and result's formats, the shift `k` from the
/// exact product's binary point to the result's, and what the ranges say of the result.
#[derive(Clone, Copy, Debug)]
pub(super) struct Product {
    ta: Fixed,
    tb: Fixed,
    tr: Fixed,
    k: i64,
    fits: bool,
    wrap: bool,
}
