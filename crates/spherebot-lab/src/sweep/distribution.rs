//! The distributions of a `[sweep]` table: how a swept key is drawn, and the
//! values that stand for its support when a sweep is checked.

use super::error::SweepError;
use spherebot_sim::error::shortest;
use spherebot_sim::rng::Xoshiro256;
use toml::Value;

/// How a swept key is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Distribution {
    /// A float in [lo, hi).
    Uniform {
        /// Lower bound (included).
        lo: f64,
        /// Upper bound (excluded, unless lo = hi).
        hi: f64,
    },
    /// mean + std·N(0, 1).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, ≥ 0.
        std: f64,
    },
    /// An integer in [lo, hi], each equally likely.
    Integer {
        /// Lower bound (included).
        lo: i64,
        /// Upper bound (included).
        hi: i64,
    },
    /// One of the values, each equally likely.
    Choice(Vec<Value>),
}

/// The names of the distributions, as written in `[sweep]`.
pub const DISTRIBUTIONS: [&str; 4] = ["uniform", "normal", "integer", "choice"];

impl Distribution {
    /// One draw.
    pub fn sample(&self, rng: &mut Xoshiro256) -> Value {
        match self {
            Self::Uniform { lo, hi } => Value::Float(lo + (hi - lo) * rng.next_f64()),
            Self::Normal { mean, std } => Value::Float(mean + std * rng.next_normal()),
            Self::Integer { lo, hi } => {
                // The span as u64 (two's complement); 0 means all of i64.
                let n = (*hi as u64).wrapping_sub(*lo as u64).wrapping_add(1);
                let k = if n == 0 { rng.next_u64() } else { rng.below(n) };
                Value::Integer((*lo as u64).wrapping_add(k) as i64)
            }
            Self::Choice(values) => values[rng.below(values.len() as u64) as usize].clone(),
        }
    }

    /// The value the sweep is checked with before it starts: the midpoint,
    /// the mean, or the first choice.
    pub fn central(&self) -> Value {
        match self {
            Self::Uniform { lo, hi } => Value::Float(0.5 * (lo + hi)),
            Self::Normal { mean, .. } => Value::Float(*mean),
            Self::Integer { lo, hi } => Value::Integer(lo + (hi - lo) / 2),
            Self::Choice(values) => values[0].clone(),
        }
    }

    /// The values a sweep is checked with before it runs, standing for the
    /// distribution's support: both ends of a uniform range (and its centre);
    /// mean and mean ± 6 std of a normal (a draw beyond has probability
    /// 2·10⁻⁹); every integer of a range of at most 1001 (else both ends and
    /// the centre); every choice. The scenario's valid ranges are intervals,
    /// so ends that pass mean every value between them does.
    pub fn checked_values(&self) -> Vec<Value> {
        match self {
            Self::Uniform { lo, hi } => [*lo, 0.5 * (lo + hi), *hi]
                .into_iter()
                .map(Value::Float)
                .collect(),
            Self::Normal { mean, std } => [*mean, mean - 6.0 * std, mean + 6.0 * std]
                .into_iter()
                .map(Value::Float)
                .collect(),
            Self::Integer { lo, hi } => {
                let span = i128::from(*hi) - i128::from(*lo);
                if span <= 1000 {
                    (*lo..=*hi).map(Value::Integer).collect()
                } else {
                    vec![
                        Value::Integer(*lo),
                        Value::Integer(lo + (hi - lo) / 2),
                        Value::Integer(*hi),
                    ]
                }
            }
            Self::Choice(values) => values.clone(),
        }
    }

    /// As written in the file, e.g. `uniform = [2.4, 3.6]`.
    pub fn describe(&self) -> String {
        match self {
            Self::Uniform { lo, hi } => format!("uniform = [{}, {}]", shortest(*lo), shortest(*hi)),
            Self::Normal { mean, std } => {
                format!("normal = [{}, {}]", shortest(*mean), shortest(*std))
            }
            Self::Integer { lo, hi } => format!("integer = [{lo}, {hi}]"),
            Self::Choice(values) => format!(
                "choice = [{}]",
                values.iter().map(inline).collect::<Vec<_>>().join(", ")
            ),
        }
    }

    /// Parses `{ name = parameters }` for the key `key`.
    pub(super) fn parse(key: &str, value: &Value) -> Result<Self, SweepError> {
        let err = |m: String| Err(SweepError::key(key, m));
        let shape = format!(
            "must be a one-key table {{ distribution = parameters }} with distribution one of {}",
            DISTRIBUTIONS.join(", ")
        );
        let Value::Table(t) = value else {
            return err(format!("{shape} (got {})", inline(value)));
        };
        let mut entries = t.iter();
        let (Some((name, params)), None) = (entries.next(), entries.next()) else {
            return err(format!("{shape} (got {})", inline(value)));
        };
        let number = |v: &Value| match v {
            Value::Float(x) if x.is_finite() => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        // `[a, b]` of two finite numbers.
        let pair = |what: &str| -> Result<(f64, f64), SweepError> {
            let bad = || {
                SweepError::key(
                    key,
                    format!(
                        "{name} must be [{what}], two finite numbers (got {name} = {})",
                        inline(params)
                    ),
                )
            };
            match params {
                Value::Array(a) if a.len() == 2 => Ok((
                    number(&a[0]).ok_or_else(bad)?,
                    number(&a[1]).ok_or_else(bad)?,
                )),
                _ => Err(bad()),
            }
        };
        match name.as_str() {
            "uniform" => {
                let (lo, hi) = pair("lo, hi")?;
                if lo > hi {
                    return err(format!(
                        "uniform: lo must not exceed hi (got {})",
                        Self::Uniform { lo, hi }.describe()
                    ));
                }
                Ok(Self::Uniform { lo, hi })
            }
            "normal" => {
                let (mean, std) = pair("mean, std")?;
                if std < 0.0 {
                    return err(format!(
                        "normal: std must not be negative (got {})",
                        Self::Normal { mean, std }.describe()
                    ));
                }
                Ok(Self::Normal { mean, std })
            }
            "integer" => {
                let ints = match params {
                    Value::Array(a) if a.len() == 2 => match (&a[0], &a[1]) {
                        (Value::Integer(lo), Value::Integer(hi)) => Some((*lo, *hi)),
                        _ => None,
                    },
                    _ => None,
                };
                let Some((lo, hi)) = ints else {
                    return err(format!(
                        "integer must be [lo, hi], two integers (got integer = {})",
                        inline(params)
                    ));
                };
                if lo > hi {
                    return err(format!(
                        "integer: lo must not exceed hi (got integer = [{lo}, {hi}])"
                    ));
                }
                Ok(Self::Integer { lo, hi })
            }
            "choice" => match params {
                Value::Array(a) if !a.is_empty() => Ok(Self::Choice(a.clone())),
                _ => err(format!(
                    "choice must be a non-empty array of values (got choice = {})",
                    inline(params)
                )),
            },
            other if !params.is_array() => err(format!(
                "{key}.{other} = {} is not a distribution: write \"{key}.{other}\" = {{ uniform = [lo, hi] }} (or normal, integer, choice), the dotted key quoted",
                inline(params)
            )),
            other => err(format!(
                "unknown distribution {other:?} (valid: {})",
                DISTRIBUTIONS.join(", ")
            )),
        }
    }
}

/// A TOML value on one line, as in an inline table; a float in its
/// shortest form (`1e300`, not 301 digits).
pub(super) fn inline(v: &Value) -> String {
    match v {
        // A float stays one (`2.0`), so that "two integers (got [2.0, 3.0])" reads right.
        Value::Float(x) if x.is_finite() => {
            let text = shortest(*x);
            if text.contains(['.', 'e']) {
                text
            } else {
                text + ".0"
            }
        }
        Value::Array(a) => format!("[{}]", a.iter().map(inline).collect::<Vec<_>>().join(", ")),
        Value::Table(t) => format!(
            "{{ {} }}",
            t.iter()
                .map(|(k, v)| {
                    let bare = k
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    let key = if bare && !k.is_empty() {
                        k.clone()
                    } else {
                        Value::from(k.as_str()).to_string()
                    };
                    format!("{key} = {}", inline(v))
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => other
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
    }
}
