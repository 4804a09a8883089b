//! The one validation layer of numeric options, and of the gripper names: every number a
//! user types is parsed by one of these, so it is finite and within a range that fits memory
//! and time, and clap refuses anything else with the range in its message (exit status 2)
//! before a command starts.

/// A real number in `[lo, hi]` (`lo` excluded when `lo_open`), finite.
fn real(lo: f64, hi: f64, lo_open: bool) -> impl Fn(&str) -> Result<f64, String> + Clone {
    move |value: &str| {
        let x: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{value}` is not a number"))?;
        let above = if lo_open { x > lo } else { x >= lo };
        if x.is_finite() && above && x <= hi {
            Ok(x)
        } else {
            let open = if lo_open { "(" } else { "[" };
            Err(format!("{x} is outside {open}{lo}, {hi}]"))
        }
    }
}

/// A real number in `(0, hi]`.
pub fn positive(hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    real(0.0, hi, true)
}

/// A real number in `[lo, hi]`.
pub fn between(lo: f64, hi: f64) -> impl Fn(&str) -> Result<f64, String> + Clone {
    real(lo, hi, false)
}

/// A probability in `[0, 1]`.
pub fn probability(value: &str) -> Result<f64, String> {
    between(0.0, 1.0)(value)
}

/// A whole number in `[lo, hi]`.
pub fn count(lo: u64, hi: u64) -> impl Fn(&str) -> Result<u64, String> + Clone {
    move |value: &str| {
        let n: u64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{value}` is not a whole number"))?;
        if (lo..=hi).contains(&n) {
            Ok(n)
        } else {
            Err(format!("{n} is outside [{lo}, {hi}]"))
        }
    }
}

/// A whole number in `[lo, hi]`, as `usize`.
pub fn size(lo: usize, hi: usize) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |value: &str| count(lo as u64, hi as u64)(value).map(|n| n as usize)
}

/// A whole number in `[lo, hi]`, as `u32`.
pub fn count32(lo: u32, hi: u32) -> impl Fn(&str) -> Result<u32, String> + Clone {
    move |value: &str| count(u64::from(lo), u64::from(hi))(value).map(|n| n as u32)
}

/// `--gripper`: `suction`, `parallel-jaw`, or (with `both_allowed`) `both`, parsed once by
/// clap into [`shm_types::Grippers`]; any other name is refused with the list.
pub fn grippers(
    both_allowed: bool,
) -> impl clap::builder::TypedValueParser<Value = shm_types::Grippers> {
    use clap::builder::TypedValueParser;
    use shm_types::Grippers;
    let choices: Vec<Grippers> = Grippers::ALL
        .into_iter()
        .filter(|&g| both_allowed || g != Grippers::Both)
        .collect();
    clap::builder::PossibleValuesParser::new(choices.iter().map(|g| g.name()))
        .map(|name: String| Grippers::parse(&name).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_what_would_run_away() {
        let rate = positive(10_000.0);
        assert_eq!(rate("120"), Ok(120.0));
        for bad in ["0", "-5", "nan", "inf", "1e400", "10001", "x"] {
            assert!(rate(bad).is_err(), "{bad}");
        }
        assert!(rate("0").unwrap_err().contains("(0, 10000]"));
        assert_eq!(probability("0"), Ok(0.0));
        assert!(probability("1.5").is_err());
        let guesses = size(1, 100_000);
        for bad in ["0", "18446744073709551615", "4294967295", "-1", "1.5"] {
            assert!(guesses(bad).is_err(), "{bad}");
        }
        assert_eq!(guesses("400"), Ok(400));
    }
}
