//! Unit conversions at the library's edges. Inside, everything is SI.

/// Vacuum permeability µ0 in T·m/A (CODATA 2018 value, 4π×10⁻⁷ to 10 digits).
pub const MU_0: f64 = 1.256_637_062_12e-6;

/// Metres per millimetre.
pub const M_PER_MM: f64 = 1e-3;

/// Tesla per millitesla.
pub const T_PER_MT: f64 = 1e-3;

/// Millimetres to metres.
#[inline]
pub fn mm_to_m(length_mm: f64) -> f64 {
    length_mm * M_PER_MM
}

/// Metres to millimetres.
#[inline]
pub fn m_to_mm(length_m: f64) -> f64 {
    length_m / M_PER_MM
}

/// Newton per millinewton.
pub const N_PER_MN: f64 = 1e-3;

/// Newtons to millinewtons.
#[inline]
pub fn n_to_mn(force_n: f64) -> f64 {
    force_n / N_PER_MN
}

/// Millitesla to tesla.
#[inline]
pub fn mt_to_t(field_mt: f64) -> f64 {
    field_mt * T_PER_MT
}

/// Tesla to millitesla.
#[inline]
pub fn t_to_mt(field_t: f64) -> f64 {
    field_t / T_PER_MT
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip() {
        assert_eq!(m_to_mm(mm_to_m(25.0)), 25.0);
        assert_eq!(t_to_mt(mt_to_t(20.0)), 20.0);
        assert!((MU_0 - 4.0e-7 * std::f64::consts::PI).abs() < 1e-15);
    }
}
