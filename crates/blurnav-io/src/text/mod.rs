//! Text recordings: `t x y p` lines (RPG layout, `t` in seconds) and CSV
//! with a header line naming the columns and the time unit.
//!
//! Metadata rides in `# key value` comment lines before the first event
//! (`width`, `height`, `camera`, `start_time_us`), which `numpy.loadtxt`
//! and `pandas.read_csv(comment="#")` skip. A first data line of exactly two
//! integers (`width height`, as E2VID-style files have) also sets the size.

mod decoder;
mod encoder;

pub(crate) use decoder::open;
pub(crate) use encoder::TextEncoder;

/// Parse a decimal number and scale it by `10^pow10`, rounding half away
/// from zero, without going through binary floating point (so `0.005748`
/// s is exactly 5748 µs). Exponent notation falls back to `f64`.
pub(crate) fn parse_scaled(s: &str, pow10: i32) -> Option<i64> {
    let s = s.trim();
    if s.contains(['e', 'E']) {
        let v: f64 = s.parse().ok()?;
        let scaled = (v * 10f64.powi(pow10)).round();
        return (scaled.is_finite() && scaled.abs() < 9.0e18).then_some(scaled as i64);
    }
    let (neg, digits) = match s.as_bytes().first()? {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    let (int_part, frac_part) = digits.split_once('.').unwrap_or((digits, ""));
    if int_part.is_empty() && frac_part.is_empty() {
        return None;
    }
    if !int_part
        .bytes()
        .chain(frac_part.bytes())
        .all(|b| b.is_ascii_digit())
    {
        return None;
    }
    // value = int.frac; shift the decimal point by pow10 places.
    let mut mantissa: i128 = 0;
    let mut all = int_part.bytes().chain(frac_part.bytes());
    let keep = int_part.len() as i64 + i64::from(pow10); // digits left of the new point
    let mut round_digit = 0u8;
    let mut taken = 0i64;
    for b in all.by_ref() {
        if taken == keep.max(0) {
            round_digit = b - b'0';
            break;
        }
        mantissa = mantissa
            .checked_mul(10)?
            .checked_add(i128::from(b - b'0'))?;
        if mantissa > i128::from(i64::MAX) {
            return None;
        }
        taken += 1;
    }
    // Pad with zeros when the number has fewer digits than the shift needs.
    while taken < keep {
        mantissa = mantissa.checked_mul(10)?;
        taken += 1;
    }
    if keep < 0 {
        // Shifted past every digit: |value| < 0.1 after scaling, rounds to 0.
        mantissa = 0;
        round_digit = 0;
    }
    if round_digit >= 5 {
        mantissa += 1;
    }
    let v = i64::try_from(mantissa).ok()?;
    Some(if neg { -v } else { v })
}

/// Parse a polarity: `1`/`0`/`-1`, `true`/`false`, or any number (> 0 is ON).
pub(crate) fn parse_polarity(s: &str) -> Option<bool> {
    match s.trim() {
        "1" => Some(true),
        "0" | "-1" => Some(false),
        t if t.eq_ignore_ascii_case("true") || t.eq_ignore_ascii_case("on") => Some(true),
        t if t.eq_ignore_ascii_case("false") || t.eq_ignore_ascii_case("off") => Some(false),
        t => t
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(|v| v > 0.0),
    }
}

/// Parse a pixel coordinate (integer, or a float with zero fraction).
pub(crate) fn parse_coord(s: &str) -> Option<u16> {
    let s = s.trim();
    if let Ok(v) = s.parse::<u16>() {
        return Some(v);
    }
    let v: f64 = s.parse().ok()?;
    (v.fract() == 0.0 && (0.0..=65535.0).contains(&v)).then_some(v as u16)
}

/// `µs` as seconds with exactly six decimals.
pub(crate) fn format_seconds(t_us: i64, out: &mut String) {
    use std::fmt::Write;
    let sign = if t_us < 0 { "-" } else { "" };
    let a = t_us.unsigned_abs();
    let _ = write!(out, "{sign}{}.{:06}", a / 1_000_000, a % 1_000_000);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimal_scaling_is_exact() {
        assert_eq!(parse_scaled("0.005748000", 6), Some(5748));
        assert_eq!(parse_scaled("0.000779999", 6), Some(780));
        assert_eq!(parse_scaled("0.0007794", 6), Some(779));
        assert_eq!(parse_scaled("12", 6), Some(12_000_000));
        assert_eq!(parse_scaled("-1.5", 6), Some(-1_500_000));
        assert_eq!(parse_scaled(".25", 3), Some(250));
        assert_eq!(parse_scaled("1500", -3), Some(2));
        assert_eq!(parse_scaled("1499", -3), Some(1));
        assert_eq!(parse_scaled("4", -3), Some(0));
        assert_eq!(parse_scaled("1e-3", 6), Some(1000));
        assert_eq!(parse_scaled("1.2.3", 6), None);
        assert_eq!(parse_scaled("", 6), None);
        assert_eq!(parse_scaled("-", 6), None);
        assert_eq!(parse_scaled("99999999999999999999999", 6), None);
        for t in [
            0i64,
            1,
            -1,
            999_999,
            1_000_000,
            -1_234_567,
            1_605_537_493_718_345,
        ] {
            let mut s = String::new();
            format_seconds(t, &mut s);
            assert_eq!(parse_scaled(&s, 6), Some(t), "{s}");
        }
    }

    #[test]
    fn polarity_words() {
        assert_eq!(parse_polarity("1"), Some(true));
        assert_eq!(parse_polarity("-1"), Some(false));
        assert_eq!(parse_polarity("True"), Some(true));
        assert_eq!(parse_polarity("x"), None);
    }
}
