//! Declared parameters: name, default, meaning, range and whether it may change at run time,
//! and the checks a value must pass, at start and when set through the parameter services
//! (the reason reaches the caller). The same spec gives `--help` its lines and
//! `describe_parameters` its `ParameterDescriptor`s, so the two cannot disagree.

use std::sync::Arc;

use ros2_client::{NumericRange, ParameterDescriptor, ParameterValue};

/// Why a start-up-only parameter is refused at run time (`additional_constraints`).
pub const START_UP_ONLY: &str = "read at start-up only: restart the node to change it";

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    pub name: String,
    pub default: ParameterValue,
    pub doc: &'static str,
    /// Inclusive bounds, checked at start and at every set.
    pub range: NumericRange,
    /// Rules a range cannot say, in words (`> 0`, `below lead_pole_hz`, ...).
    pub constraints: &'static str,
    /// The node reads it again while running; otherwise it is read-only after start-up.
    pub live: bool,
}

impl ParamSpec {
    fn new(name: impl Into<String>, default: ParameterValue, doc: &'static str) -> Self {
        ParamSpec {
            name: name.into(),
            default,
            doc,
            range: NumericRange::NotSpecified,
            constraints: "",
            live: false,
        }
    }

    /// Bounds of a double parameter, inclusive.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.range = NumericRange::FloatingPointRange {
            from_value: min,
            to_value: max,
            step: 0.0,
        };
        self
    }

    /// Bounds of an integer parameter, inclusive.
    pub fn int_range(mut self, min: i64, max: i64) -> Self {
        self.range = NumericRange::IntegerRange {
            from_value: min,
            to_value: max,
            step: 0,
        };
        self
    }

    pub fn constraints(mut self, text: &'static str) -> Self {
        self.constraints = text;
        self
    }

    /// The node applies a new value while it runs (a gain, a limit, a window).
    pub fn live(mut self) -> Self {
        self.live = true;
        self
    }

    /// What `describe_parameters` answers for it.
    pub fn descriptor(&self) -> ParameterDescriptor {
        let constraints = match (self.live, self.constraints) {
            (true, c) => c.to_string(),
            (false, "") => START_UP_ONLY.to_string(),
            (false, c) => format!("{c}; {START_UP_ONLY}"),
        };
        ParameterDescriptor {
            name: self.name.clone(),
            param_type: self.default.to_parameter_type(),
            description: self.doc.to_string(),
            additional_constraints: constraints,
            read_only: !self.live,
            dynamic_typing: false,
            range: self.range.clone(),
        }
    }

    /// The range and the live/start-up rule, as `--help` shows them after the description.
    pub fn help_suffix(&self) -> String {
        let mut s = String::new();
        match &self.range {
            NumericRange::FloatingPointRange {
                from_value,
                to_value,
                ..
            } => s += &format!(" [{}, {}]", compact(*from_value), compact(*to_value)),
            NumericRange::IntegerRange {
                from_value,
                to_value,
                ..
            } => s += &format!(" [{from_value}, {to_value}]"),
            NumericRange::NotSpecified => {}
        }
        if !self.constraints.is_empty() {
            s += &format!(" ({})", self.constraints);
        }
        s += if self.live { " [live]" } else { " [start-up]" };
        s
    }
}

pub fn double(name: impl Into<String>, default: f64, doc: &'static str) -> ParamSpec {
    ParamSpec::new(name, ParameterValue::Double(default), doc)
}

pub fn integer(name: impl Into<String>, default: i64, doc: &'static str) -> ParamSpec {
    ParamSpec::new(name, ParameterValue::Integer(default), doc)
}

pub fn boolean(name: impl Into<String>, default: bool, doc: &'static str) -> ParamSpec {
    ParamSpec::new(name, ParameterValue::Boolean(default), doc)
}

pub fn string(name: impl Into<String>, default: &str, doc: &'static str) -> ParamSpec {
    ParamSpec::new(name, ParameterValue::String(default.into()), doc)
}

pub fn strings(name: impl Into<String>, default: &[&str], doc: &'static str) -> ParamSpec {
    ParamSpec::new(
        name,
        ParameterValue::StringArray(default.iter().map(|s| s.to_string()).collect()),
        doc,
    )
}

/// The parameters every node of the suite has, besides its own.
pub fn common() -> Vec<ParamSpec> {
    vec![
        boolean(
            "use_sim_time",
            false,
            "use /clock (rosgraph_msgs/msg/Clock) as time",
        ),
        integer(
            "realtime_priority",
            0,
            "run under SCHED_FIFO at this priority (1-99; needs root), 0: normal",
        )
        .int_range(0, 99),
    ]
}

/// A number as a person reads it: `{}` would print 1e300 with 301 digits.
pub fn compact(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Accepts or refuses a new value of a parameter, with the reason.
pub type Validator = Arc<dyn Fn(&str, &ParameterValue) -> Result<(), String> + Send + Sync>;

/// A value given for a parameter declared as `declared`: an integer where a double is declared
/// is taken as that double (`-p kp:=1` means 1.0), any other type change is refused.
pub fn coerce(declared: &ParameterValue, given: &ParameterValue) -> Result<ParameterValue, String> {
    use ParameterValue as V;
    match (declared, given) {
        (V::Double(_), V::Integer(i)) => Ok(V::Double(*i as f64)),
        (V::DoubleArray(_), V::IntegerArray(v)) => {
            Ok(V::DoubleArray(v.iter().map(|i| *i as f64).collect()))
        }
        (V::StringArray(_), V::StringArray(_))
        | (V::Double(_), V::Double(_))
        | (V::Integer(_), V::Integer(_))
        | (V::Boolean(_), V::Boolean(_))
        | (V::String(_), V::String(_))
        | (V::DoubleArray(_), V::DoubleArray(_))
        | (V::IntegerArray(_), V::IntegerArray(_))
        | (V::BooleanArray(_), V::BooleanArray(_)) => Ok(given.clone()),
        (V::StringArray(_), V::String(s)) => Ok(V::StringArray(vec![s.clone()])),
        _ => Err(format!("expected {}, got {}", kind(declared), kind(given))),
    }
}

pub fn kind(v: &ParameterValue) -> &'static str {
    use ParameterValue as V;
    match v {
        V::NotSet => "nothing",
        V::Boolean(_) => "a bool",
        V::Integer(_) => "an integer",
        V::Double(_) => "a double",
        V::String(_) => "a string",
        V::ByteArray(_) => "bytes",
        V::BooleanArray(_) => "a bool list",
        V::IntegerArray(_) => "an integer list",
        V::DoubleArray(_) => "a double list",
        V::StringArray(_) => "a string list",
    }
}

pub fn show(v: &ParameterValue) -> String {
    use ParameterValue as V;
    match v {
        V::Boolean(b) => b.to_string(),
        V::Integer(i) => i.to_string(),
        V::Double(d) => d.to_string(),
        V::String(s) => format!("{s:?}"),
        V::StringArray(s) => format!("{s:?}"),
        other => format!("{other:?}"),
    }
}

/// A finite number > 0, or a refusal naming the parameter (`name`), for values with no upper
/// bound.
pub fn positive(name: &str, v: &ParameterValue) -> Result<f64, String> {
    match v {
        ParameterValue::Double(x) if x.is_finite() && *x > 0.0 => Ok(*x),
        ParameterValue::Double(x) => Err(format!(
            "parameter '{name}' must be a finite number > 0, got {}",
            compact(*x)
        )),
        other => Err(format!(
            "parameter '{name}' must be a number, got {}",
            kind(other)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_become_doubles_other_type_changes_are_refused() {
        let d = ParameterValue::Double(0.5);
        assert_eq!(
            coerce(&d, &ParameterValue::Integer(2)),
            Ok(ParameterValue::Double(2.0))
        );
        assert!(
            coerce(&d, &ParameterValue::String("x".into()))
                .unwrap_err()
                .contains("expected a double")
        );
        assert!(positive("kp", &ParameterValue::Double(f64::NAN)).is_err());
        assert_eq!(
            positive("kp", &ParameterValue::Double(-1e300)).unwrap_err(),
            "parameter 'kp' must be a finite number > 0, got -1e300"
        );
        assert_eq!(positive("kp", &ParameterValue::Double(0.3)), Ok(0.3));
    }

    #[test]
    fn a_spec_is_described_as_help_shows_it() {
        let s = double("window_s", 1.0, "sliding window, s").range(0.01, 3600.0);
        let d = s.descriptor();
        assert!(d.read_only);
        assert_eq!(d.description, "sliding window, s");
        assert_eq!(d.additional_constraints, START_UP_ONLY);
        assert_eq!(s.help_suffix(), " [0.01, 3600] [start-up]");
        let live = s.clone().live();
        assert!(!live.descriptor().read_only);
        assert_eq!(live.descriptor().additional_constraints, "");
        assert!(d.check_range(&ParameterValue::Double(1e4)).is_err());
        assert!(d.check_range(&ParameterValue::Double(2.0)).is_ok());
        assert_eq!(compact(1e300), "1e300");
        assert_eq!(compact(0.003), "0.003");
    }
}
