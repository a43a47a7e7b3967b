//! The angle counters' strobe as vector lanes: the six joints' counts stepped, wrapped modulo the
//! turn and checked against their limits at once. A strobe that steps a joint comes every
//! iteration, millions of times a second, and the compiler's own vectors for six words leave
//! two joints scalar. This module and `jit` are the crate's only `unsafe` code: here the host's
//! SSE2 vector instructions (x86-64's baseline), each block with its SAFETY.

use isa::machine::{AngleUnit, JOINTS};

/// The counters stepped by `steps` (`isa::machine::joint_bytes`: one byte a joint, -1, 0 or +1,
/// bytes 6 and 7 zero), each modulo the turn; returns whether a joint is then past one of its
/// limits (`AngleUnit::signed` against `limit_lo`, `limit_hi`).
#[inline(always)]
pub(crate) fn step(angles: &mut AngleUnit, steps: u64) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        sse2(angles, steps)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        portable(angles, steps)
    }
}

/// The counters stepped by `steps` (one byte a joint: -1, 0 or +1) and whether a joint is then
/// past a limit, as eight lanes of 32 bits (the last two idle) and no jump. Counts are below
/// `n`, at most 2^20 (`MachineConfig`): no lane overflows.
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
#[inline(always)]
fn portable(angles: &mut AngleUnit, steps: u64) -> bool {
    let n = angles.n as i32;
    let half = (angles.n / 2) as i32;
    let step = steps.to_le_bytes();
    let (mut count, mut lo, mut hi) = ([0i32; 8], [0i32; 8], [0i32; 8]);
    for j in 0..JOINTS {
        count[j] = angles.counters[j] as i32;
        lo[j] = angles.limit_lo[j];
        hi[j] = angles.limit_hi[j];
    }
    let mut outside = 0;
    for j in 0..8 {
        // One step up or down passes `n - 1` or 0 only by wrapping: to `n`, or to -1.
        let v = count[j] + i32::from(step[j] as i8);
        let v = v + (n & (v >> 31));
        let v = v & -i32::from(v != n);
        count[j] = v;
        // `AngleUnit::signed`, against the joint's limits (an idle lane: 0 within 0 and 0).
        let signed = v - (n & ((half - v) >> 31));
        outside |= i32::from(signed < lo[j]) | i32::from(signed > hi[j]);
    }
    angles.counters = core::array::from_fn(|j| count[j] as u32);
    outside != 0
}

/// [`portable`] in two SSE2 vectors (x86-64's baseline, always there): the joints 1 to 4 and
/// 5, 6 and two idle lanes.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn sse2(angles: &mut AngleUnit, steps: u64) -> bool {
    use core::arch::x86_64::{
        __m128i, _mm_add_epi32, _mm_and_si128, _mm_andnot_si128, _mm_cmpeq_epi32, _mm_cmpgt_epi32,
        _mm_cvtsi64_si128, _mm_loadl_epi64, _mm_loadu_si128, _mm_movemask_epi8, _mm_or_si128,
        _mm_set1_epi32, _mm_srai_epi32, _mm_storel_epi64, _mm_storeu_si128, _mm_sub_epi32,
        _mm_unpackhi_epi16, _mm_unpacklo_epi8, _mm_unpacklo_epi16,
    };
    const _: () = assert!(JOINTS == 6, "four joints and two in the vectors");
    // SAFETY: SSE2 is part of x86-64. The loads read `counters`, `limit_lo` and `limit_hi`
    // (six 32-bit words each) as their first four words and their last two (the upper half of
    // the second vector is zero), and the stores write the counters' six words the same way:
    // every access is within its array, and unaligned accesses are allowed.
    unsafe {
        let n = _mm_set1_epi32(angles.n as i32);
        let half = _mm_set1_epi32((angles.n / 2) as i32);
        // The step bytes, each in both bytes of a 16-bit lane, then in all four of a 32-bit
        // lane: an arithmetic shift right by 24 sign-extends it.
        let bytes = _mm_cvtsi64_si128(steps as i64);
        let words = _mm_unpacklo_epi8(bytes, bytes);
        let step_lo = _mm_srai_epi32(_mm_unpacklo_epi16(words, words), 24);
        let step_hi = _mm_srai_epi32(_mm_unpackhi_epi16(words, words), 24);
        let lanes = |a: &[i32; JOINTS]| -> (__m128i, __m128i) {
            let p = a.as_ptr();
            (_mm_loadu_si128(p.cast()), _mm_loadl_epi64(p.add(4).cast()))
        };
        let counters = angles.counters.map(|c| c as i32);
        let (count_lo, count_hi) = lanes(&counters);
        let (lo_lo, lo_hi) = lanes(&angles.limit_lo);
        let (hi_lo, hi_hi) = lanes(&angles.limit_hi);
        let step = |count: __m128i, step: __m128i, lo: __m128i, hi: __m128i| {
            // One step up or down passes `n - 1` or 0 only by wrapping: to `n`, or to -1.
            let v = _mm_add_epi32(count, step);
            let v = _mm_add_epi32(v, _mm_and_si128(n, _mm_srai_epi32(v, 31)));
            let v = _mm_andnot_si128(_mm_cmpeq_epi32(v, n), v);
            // `AngleUnit::signed`, against the joint's limits (an idle lane: 0 within 0 and 0).
            let above_half = _mm_srai_epi32(_mm_sub_epi32(half, v), 31);
            let signed = _mm_sub_epi32(v, _mm_and_si128(n, above_half));
            let outside = _mm_or_si128(_mm_cmpgt_epi32(lo, signed), _mm_cmpgt_epi32(signed, hi));
            (v, outside)
        };
        let (v_lo, out_lo) = step(count_lo, step_lo, lo_lo, hi_lo);
        let (v_hi, out_hi) = step(count_hi, step_hi, lo_hi, hi_hi);
        let p = angles.counters.as_mut_ptr();
        _mm_storeu_si128(p.cast(), v_lo);
        _mm_storel_epi64(p.add(4).cast(), v_hi);
        _mm_movemask_epi8(_mm_or_si128(out_lo, out_hi)) != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The vector code equals the portable lanes, and both the angle unit's own
        /// comparator and a plain count of the steps, on any counts and steps: counts near the
        /// wrap and near half a turn (where the signed angle turns) or anywhere; one joint's
        /// limits about its new angle, inside or just past it, the others' wide open.
        #[test]
        fn vectors_equal_the_lanes_and_the_angle_unit(
            n in 4u32..=1 << 20,
            counts in proptest::array::uniform6((0u32..8, any::<u32>())),
            steps in proptest::array::uniform6(-1i8..=1),
            tight in 0..JOINTS,
            below in -2i32..=1,
            above in -1i32..=2,
        ) {
            let mut angles = AngleUnit::new(n);
            for (c, (edge, any)) in angles.counters.iter_mut().zip(counts) {
                *c = match edge {
                    0 => 0,
                    1 => n - 1,
                    2 => n / 2,
                    3 => n / 2 + 1,
                    4 => n / 2 - 1,
                    _ => any % n,
                };
            }
            let mut expected = angles.clone();
            let before = expected.counters.map(i64::from);
            for ((c, s), old) in expected.counters.iter_mut().zip(steps).zip(before) {
                *c = angles.wrap(old + i64::from(s));
            }
            let angle = angles.signed(expected.counters[tight]);
            angles.limit_lo[tight] = angle + below;
            angles.limit_hi[tight] = angle + above;
            expected.limit_lo = angles.limit_lo;
            expected.limit_hi = angles.limit_hi;
            let past = below > 0 || above < 0;
            prop_assert_eq!(expected.conditions().3, past);
            let packed = isa::machine::joint_bytes(&steps);
            let mut lanes = angles.clone();
            let outside = portable(&mut lanes, packed);
            prop_assert_eq!(lanes.counters, expected.counters);
            prop_assert_eq!(outside, past);
            #[cfg(target_arch = "x86_64")]
            {
                let mut vectors = angles.clone();
                let outside = sse2(&mut vectors, packed);
                prop_assert_eq!(vectors.counters, expected.counters);
                prop_assert_eq!(outside, past);
            }
        }
    }
}
