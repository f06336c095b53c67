//! Full-precision number text: the shortest decimal that reads back to the same f64
//! (SPEC §7). `ryu` does this an order of magnitude faster than `format!("{}")`.

/// Appends the shortest round-trip text of `x` to `out`. Integral values keep a `.0`;
/// non-finite values are written as `NaN`, `inf` or `-inf`.
///
/// ```
/// let mut s = String::new();
/// magplan::report::push_f64(&mut s, 0.1 + 0.2);
/// assert_eq!(s.parse::<f64>().unwrap(), 0.1 + 0.2);
/// ```
#[inline]
pub fn push_f64(out: &mut String, x: f64) {
    if x.is_finite() {
        let mut buf = ryu::Buffer::new();
        out.push_str(buf.format_finite(x));
    } else if x.is_nan() {
        out.push_str("NaN");
    } else if x > 0.0 {
        out.push_str("inf");
    } else {
        out.push_str("-inf");
    }
}

/// Appends a length given in metres as millimetres, at full precision.
#[inline]
pub fn push_f64_mm_from_m(out: &mut String, length_m: f64) {
    push_f64(out, crate::units::m_to_mm(length_m));
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn round_trips_every_finite_value(x in proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO) {
            let mut s = String::new();
            push_f64(&mut s, x);
            prop_assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
    }

    #[test]
    fn non_finite_values_are_spelled_out() {
        let mut s = String::new();
        push_f64(&mut s, f64::NAN);
        s.push(',');
        push_f64(&mut s, f64::NEG_INFINITY);
        assert_eq!(s, "NaN,-inf");
    }
}
