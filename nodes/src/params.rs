//! Declared parameters: name, default and meaning, and the checks a value must pass, at start
//! and when set at run time through the parameter services (the reason reaches the caller).

use std::sync::Arc;

use ros2_client::ParameterValue;

/// One declared parameter.
#[derive(Debug, Clone)]
pub struct ParamSpec {
    pub name: String,
    pub default: ParameterValue,
    pub doc: &'static str,
}

pub fn double(name: impl Into<String>, default: f64, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name: name.into(),
        default: ParameterValue::Double(default),
        doc,
    }
}

pub fn integer(name: impl Into<String>, default: i64, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name: name.into(),
        default: ParameterValue::Integer(default),
        doc,
    }
}

pub fn boolean(name: impl Into<String>, default: bool, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name: name.into(),
        default: ParameterValue::Boolean(default),
        doc,
    }
}

pub fn string(name: impl Into<String>, default: &str, doc: &'static str) -> ParamSpec {
    ParamSpec {
        name: name.into(),
        default: ParameterValue::String(default.into()),
        doc,
    }
}

pub fn strings(name: impl Into<String>, default: &[&str], doc: &'static str) -> ParamSpec {
    ParamSpec {
        name: name.into(),
        default: ParameterValue::StringArray(default.iter().map(|s| s.to_string()).collect()),
        doc,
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

/// A finite double in `[min, max]`, or a refusal saying so.
pub fn check_range(name: &str, v: &ParameterValue, min: f64, max: f64) -> Result<f64, String> {
    let x = match v {
        ParameterValue::Double(x) => *x,
        ParameterValue::Integer(i) => *i as f64,
        other => return Err(format!("{name} must be a number, got {}", kind(other))),
    };
    if !x.is_finite() || x < min || x > max {
        return Err(format!("{name} must be in [{min}, {max}], got {x}"));
    }
    Ok(x)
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
        assert!(check_range("kp", &ParameterValue::Double(f64::NAN), 0.0, 1.0).is_err());
        assert!(check_range("kp", &ParameterValue::Double(-1.0), 0.0, 1.0).is_err());
        assert_eq!(
            check_range("kp", &ParameterValue::Double(0.3), 0.0, 1.0),
            Ok(0.3)
        );
    }
}
