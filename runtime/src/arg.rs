//! Range checks for command-line values, declared once: clap calls these
//! as value parsers, so every binary refuses a bad value before anything
//! runs, naming the option and the range (exit 2). A parser says what the
//! value must be; clap adds which option and which value.

/// Longest time a timeout or a wait may be given [s]: a day. Anything
/// longer is a typo (or 1e300), and would hang a process for ever.
pub const MAX_SECONDS: f64 = 86_400.0;

fn number(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| format!("`{s}` is not a number"))
}

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err("must be a finite number > 0".into())
    }
}

/// A finite number ≥ 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err("must be a finite number >= 0".into())
    }
}

/// A time in (0, [`MAX_SECONDS`]] seconds.
pub fn seconds(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v <= MAX_SECONDS {
        Ok(v)
    } else {
        Err(format!("must be a number of seconds in (0, {MAX_SECONDS}]"))
    }
}

/// A share in (0, 1].
pub fn share(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err("must be a share of the period in (0, 1]".into())
    }
}

/// A share in [0, 1).
pub fn share_below_one(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err("must be a share of the period in [0, 1)".into())
    }
}

/// An angle in (0, π] [rad].
pub fn angle(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v <= std::f64::consts::PI {
        Ok(v)
    } else {
        Err("must be an angle in (0, pi] rad".into())
    }
}

/// A count of at least 1 (periods, commands).
pub fn at_least_one(s: &str) -> Result<u32, String> {
    match s.trim().parse::<u32>() {
        Ok(v) if v >= 1 => Ok(v),
        _ => Err(format!("must be a whole number in 1..={}", u32::MAX)),
    }
}

/// Who may pair with the process (`--pair`; [`balbot_core::pairing::PairRule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PairArg {
    /// Only a process with this one's own parent (the launcher's children).
    Siblings,
    /// The first peer; later ones on the operator's word (SIGUSR1).
    Operator,
}

impl From<PairArg> for balbot_core::pairing::PairRule {
    fn from(a: PairArg) -> Self {
        match a {
            PairArg::Siblings => Self::Siblings,
            PairArg::Operator => Self::Operator,
        }
    }
}

/// A value enum's name on the command line (to hand an option on).
pub fn value_name(v: impl clap::ValueEnum) -> String {
    v.to_possible_value().map_or_else(String::new, |p| p.get_name().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_parser_takes_its_range_and_refuses_the_rest() {
        assert_eq!(positive("2.5"), Ok(2.5));
        for bad in ["0", "-1", "NaN", "inf", "x"] {
            assert!(positive(bad).is_err(), "{bad}");
        }
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-0.1").is_err());
        assert_eq!(seconds("10"), Ok(10.0));
        for bad in ["0", "1e300", "NaN", "-5"] {
            assert!(seconds(bad).is_err(), "{bad}");
        }
        assert_eq!(share("1"), Ok(1.0));
        assert!(share("0").is_err() && share("1.01").is_err());
        assert_eq!(share_below_one("0"), Ok(0.0));
        assert!(share_below_one("1").is_err());
        assert!(angle("1.5708").is_ok() && angle("-1").is_err() && angle("4").is_err());
        assert_eq!(at_least_one("3"), Ok(3));
        assert!(at_least_one("0").is_err() && at_least_one("-1").is_err());
    }
}
