//! Calendar time to sensor time.

use sonarflow_runtime::Timestamp;

/// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's `days_from_civil`).
pub fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = if y >= 0 { y } else { y - 399 } / 400;
    let yoe = y - era * 400;
    let m = m as i64;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// UTC calendar fields to a timestamp; None when a field is out of range or the time does
/// not fit nanoseconds since 1970 in 64 bits (years 1678 to 2261): a year of 65535 would
/// otherwise wrap to 1819.
pub fn utc(y: i64, mo: u32, d: u32, h: u32, mi: u32, s: u32, nanos: u64) -> Option<Timestamp> {
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60 {
        return None;
    }
    if !(-1_000_000..=1_000_000).contains(&y) || nanos >= 1_000_000_000 {
        return None;
    }
    let days = days_from_civil(y, mo, d);
    let secs = days * 86_400 + h as i64 * 3600 + mi as i64 * 60 + s as i64;
    secs.checked_mul(1_000_000_000)?
        .checked_add(nanos as i64)
        .map(Timestamp)
}

/// `YYYY-MM-DDTHH:MM:SS.fffZ` of a timestamp.
pub fn iso8601(t: Timestamp) -> String {
    let ns = t.0.rem_euclid(1_000_000_000);
    let secs = t.0.div_euclid(1_000_000_000);
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // civil_from_days
    let z = days + 719_468;
    let era = if z >= 0 { z } else { z - 146_096 } / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60,
        ns / 1_000_000
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A year beyond what 64-bit nanoseconds hold is no time, not a wrapped one.
    #[test]
    fn years_beyond_the_range_are_refused_not_wrapped() {
        assert_eq!(utc(65535, 4, 20, 0, 0, 0, 0), None);
        assert_eq!(utc(2262, 6, 1, 0, 0, 0, 0), None);
        assert_eq!(utc(i64::MAX, 1, 1, 0, 0, 0, 0), None);
        let t = utc(2261, 1, 1, 0, 0, 0, 0).expect("2261 fits");
        assert!(iso8601(t).starts_with("2261-01-01"));
    }

    #[test]
    fn known_dates() {
        // 2013-10-24T23:28:44Z is the Humminbird DAT time 1382657324.
        assert_eq!(
            utc(2013, 10, 24, 23, 28, 44, 0),
            Some(Timestamp(1_382_657_324_000_000_000))
        );
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        assert_eq!(
            iso8601(Timestamp(1_382_657_324_250_000_000)),
            "2013-10-24T23:28:44.250Z"
        );
        assert_eq!(utc(2013, 13, 1, 0, 0, 0, 0), None);
    }
}
