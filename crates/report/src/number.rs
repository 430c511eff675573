//! Numbers for people: significant digits for tables, titles and the text
//! of `ftw evaluate`.
//!
//! [`sig`] keeps trailing zeros (a table column reads as equally precise
//! rows); [`short`] drops them (labels and axis ticks). The key decision:
//! both round by `format!`'s fixed-point rounding of the decimals that the
//! magnitude leaves, never by arithmetic on `x`, so the printed value is the
//! correctly rounded decimal of the `f64`.

/// `x` with `digits` significant digits, trailing zeros kept (for tables).
pub fn sig(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A ratio S_F / S_0max as every front end shows it: a percent with four
/// decimals (`33.3300%`), the precision of the six decimals it had.
pub fn percent(ratio: f64) -> String {
    format!("{:.4}%", 100.0 * ratio)
}

/// `x` rounded to `digits` significant digits, trailing zeros dropped.
pub fn short(x: f64, digits: usize) -> String {
    let s = sig(x, digits);
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(10.178812, 6), "10.1788");
        assert_eq!(sig(0.1407401, 6), "0.140740");
        assert_eq!(sig(244.5812, 6), "244.581");
        assert_eq!(short(0.12000001, 6), "0.12");
        assert_eq!(short(3.0, 6), "3");
        assert_eq!(short(123456.7, 3), "123457");
    }
}
