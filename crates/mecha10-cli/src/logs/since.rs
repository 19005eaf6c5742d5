//! `--since`: a time ago (`30s`, `5m`, `1h30m`, `2d`, `500ms`) or an RFC 3339 timestamp
//! (`2026-12-17T17:43:00Z`, `2026-12-17 18:43:00.250+01:00`).

/// Where `--since` starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Since {
    /// This many milliseconds before now.
    Ago(i64),
    /// Milliseconds since the UNIX epoch.
    At(i64),
}

impl Since {
    /// The start in milliseconds since the UNIX epoch, `now_ms` being now.
    pub(crate) fn start_ms(self, now_ms: i64) -> i64 {
        match self {
            Since::Ago(ms) => now_ms.saturating_sub(ms),
            Since::At(ms) => ms,
        }
    }
}

/// Reads `--since`'s argument; the error is what clap shows after the argument.
pub(crate) fn parse_since(text: &str) -> Result<Since, String> {
    let text = text.trim();
    if text.len() >= 10 && text.as_bytes()[4] == b'-' {
        return rfc3339(text).map(Since::At);
    }
    duration_ms(text).map(Since::Ago)
}

fn duration_ms(text: &str) -> Result<i64, String> {
    const EXPECTED: &str = "expected a duration such as 30s, 5m, 1h30m or 2d, or an RFC 3339 time such as 2026-12-17T17:43:00Z";
    if text.is_empty() {
        return Err(EXPECTED.into());
    }
    let mut total: i64 = 0;
    let mut rest = text;
    while !rest.is_empty() {
        let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
        if digits == 0 {
            return Err(EXPECTED.into());
        }
        let number: i64 = rest[..digits]
            .parse()
            .map_err(|_| "the number is too large".to_string())?;
        rest = &rest[digits..];
        let unit_len = rest.bytes().take_while(u8::is_ascii_alphabetic).count();
        let unit_ms = match &rest[..unit_len] {
            "ms" => 1,
            "s" => 1000,
            "m" => 60_000,
            "h" => 3_600_000,
            "d" => 86_400_000,
            "" => {
                return Err(format!(
                    "give the number a unit, as in {number}s or {number}m"
                ))
            }
            other => return Err(format!("unknown unit `{other}`; use ms, s, m, h or d")),
        };
        rest = &rest[unit_len..];
        total = number
            .checked_mul(unit_ms)
            .and_then(|ms| total.checked_add(ms))
            .ok_or_else(|| "too long ago".to_string())?;
    }
    Ok(total)
}

/// `YYYY-MM-DD[T ]HH:MM:SS[.fff](Z|±HH:MM)` in milliseconds since the UNIX epoch.
fn rfc3339(text: &str) -> Result<i64, String> {
    let bad = || {
        "expected an RFC 3339 time such as 2026-12-17T17:43:00Z (with `Z` or an offset such as +01:00)".to_string()
    };
    let b = text.as_bytes();
    let num = |from: usize, len: usize| -> Option<i64> {
        let s = text.get(from..from + len)?;
        s.bytes()
            .all(|c| c.is_ascii_digit())
            .then(|| s.parse().ok())?
    };
    let sep = |i: usize, c: &[u8]| b.get(i).is_some_and(|x| c.contains(x));
    if !(sep(4, b"-") && sep(7, b"-") && sep(10, b"Tt ") && sep(13, b":") && sep(16, b":")) {
        return Err(bad());
    }
    let (y, mo, d) = (
        num(0, 4).ok_or_else(bad)?,
        num(5, 2).ok_or_else(bad)?,
        num(8, 2).ok_or_else(bad)?,
    );
    let (h, mi, s) = (
        num(11, 2).ok_or_else(bad)?,
        num(14, 2).ok_or_else(bad)?,
        num(17, 2).ok_or_else(bad)?,
    );
    if !(1..=12).contains(&mo) || d < 1 || d > days_in_month(y, mo) || h > 23 || mi > 59 || s > 60 {
        return Err(bad());
    }
    let mut i = 19;
    let mut ms = 0;
    if sep(i, b".") {
        let digits = b[i + 1..].iter().take_while(|c| c.is_ascii_digit()).count();
        if digits == 0 {
            return Err(bad());
        }
        let frac = &text[i + 1..i + 1 + digits];
        ms = format!("{frac:0<3}")[..3]
            .parse::<i64>()
            .map_err(|_| bad())?;
        i += 1 + digits;
    }
    let offset_min = match &text[i..] {
        "Z" | "z" => 0,
        zone if zone.len() == 6
            && (zone.starts_with('+') || zone.starts_with('-'))
            && sep(i + 3, b":") =>
        {
            let (oh, om) = (
                num(i + 1, 2).ok_or_else(bad)?,
                num(i + 4, 2).ok_or_else(bad)?,
            );
            if oh > 23 || om > 59 {
                return Err(bad());
            }
            let minutes = oh * 60 + om;
            if zone.starts_with('-') {
                -minutes
            } else {
                minutes
            }
        }
        _ => return Err(bad()),
    };
    let days = days_from_civil(y, mo, d);
    let seconds = ((days * 24 + h) * 60 + mi) * 60 + s.min(59) - offset_min * 60;
    Ok(seconds * 1000 + ms)
}

fn days_in_month(y: i64, m: i64) -> i64 {
    match m {
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        4 | 6 | 9 | 11 => 30,
        _ => 31,
    }
}

/// Days from 1970-01-01 to the given date of the proleptic Gregorian calendar (Howard
/// Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_are_numbers_with_units_and_may_be_combined() {
        let ok = [
            ("30s", 30_000),
            ("5m", 300_000),
            ("1h", 3_600_000),
            ("1h30m", 5_400_000),
            ("2d", 172_800_000),
            ("500ms", 500),
        ];
        for (text, ms) in ok {
            assert_eq!(parse_since(text), Ok(Since::Ago(ms)), "{text}");
        }
        assert!(parse_since("30")
            .unwrap_err()
            .contains("give the number a unit, as in 30s"));
        assert!(parse_since("5 min")
            .unwrap_err()
            .contains("give the number a unit, as in 5s"));
        assert!(parse_since("3w").unwrap_err().contains("unknown unit `w`"));
        assert!(parse_since("").is_err());
        assert!(parse_since("99999999999999999999s").is_err());
    }

    #[test]
    fn rfc3339_times_are_read_with_their_offset() {
        let at = |text: &str| match parse_since(text) {
            Ok(Since::At(ms)) => ms,
            other => panic!("{text}: {other:?}"),
        };
        assert_eq!(at("1970-01-01T00:00:00Z"), 0);
        assert_eq!(at("2026-12-17T18:00:00Z"), 1_797_530_400_000);
        assert_eq!(at("2026-12-17 19:00:00.250+01:00"), 1_797_530_400_250);
        assert_eq!(at("2026-12-17t12:30:00.5-05:30"), 1_797_530_400_500);
        assert_eq!(at("2024-02-29T00:00:00Z"), 1_709_164_800_000);
        for bad in [
            "2026-12-17T18:00:00",
            "2026-13-01T00:00:00Z",
            "2026-02-30T00:00:00Z",
            "2026-12-17T18:00Z",
        ] {
            assert!(parse_since(bad).unwrap_err().contains("RFC 3339"), "{bad}");
        }
    }
}
