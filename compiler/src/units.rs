//! What each unit measures and its factor to SI: the meaning behind the symbols of
//! `taskc_lang::Unit`.

use taskc_lang::Unit;

/// The physical kind of a quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Time,
    /// A count of time steps.
    Steps,
    Length,
    Angle,
    LinearVelocity,
    AngularVelocity,
    LinearAcceleration,
    AngularAcceleration,
}

impl Kind {
    /// How the kind is named in messages.
    pub fn describe(self) -> &'static str {
        match self {
            Kind::Time => "a time",
            Kind::Steps => "a number of steps",
            Kind::Length => "a length",
            Kind::Angle => "an angle",
            Kind::LinearVelocity => "a linear velocity",
            Kind::AngularVelocity => "an angular velocity",
            Kind::LinearAcceleration => "a linear acceleration",
            Kind::AngularAcceleration => "an angular acceleration",
        }
    }

    /// Example units, for help lines.
    pub fn examples(self) -> &'static str {
        match self {
            Kind::Time => "s, ms or min",
            Kind::Steps => "steps",
            Kind::Length => "m, cm or mm",
            Kind::Angle => "rad or deg",
            Kind::LinearVelocity => "m/s, cm/s or mm/s",
            Kind::AngularVelocity => "rad/s or deg/s",
            Kind::LinearAcceleration => "m/s^2, cm/s^2 or mm/s^2",
            Kind::AngularAcceleration => "rad/s^2 or deg/s^2",
        }
    }

    /// Whether the kind measures something linear (metres) or angular (radians); the
    /// limits of one state block must agree on it.
    pub fn family(self) -> Option<Family> {
        match self {
            Kind::Length | Kind::LinearVelocity | Kind::LinearAcceleration => Some(Family::Linear),
            Kind::Angle | Kind::AngularVelocity | Kind::AngularAcceleration => {
                Some(Family::Angular)
            }
            Kind::Time | Kind::Steps => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    Linear,
    Angular,
}

impl Family {
    pub fn describe(self) -> &'static str {
        match self {
            Family::Linear => "linear (metres)",
            Family::Angular => "angular (radians)",
        }
    }
}

pub fn kind(unit: Unit) -> Kind {
    match unit {
        Unit::Second | Unit::Millisecond | Unit::Minute => Kind::Time,
        Unit::Step => Kind::Steps,
        Unit::Metre | Unit::Centimetre | Unit::Millimetre => Kind::Length,
        Unit::Radian | Unit::Degree => Kind::Angle,
        Unit::MetrePerSecond | Unit::CentimetrePerSecond | Unit::MillimetrePerSecond => {
            Kind::LinearVelocity
        }
        Unit::RadianPerSecond | Unit::DegreePerSecond => Kind::AngularVelocity,
        Unit::MetrePerSecondSquared
        | Unit::CentimetrePerSecondSquared
        | Unit::MillimetrePerSecondSquared => Kind::LinearAcceleration,
        Unit::RadianPerSecondSquared | Unit::DegreePerSecondSquared => Kind::AngularAcceleration,
    }
}

/// The factor that takes a value in `unit` to SI (s, m, rad; steps stay steps).
pub fn si_factor(unit: Unit) -> f64 {
    const DEGREE: f64 = std::f64::consts::PI / 180.0;
    match unit {
        Unit::Second | Unit::Step | Unit::Metre | Unit::Radian => 1.0,
        Unit::Millisecond => 1e-3,
        Unit::Minute => 60.0,
        Unit::Centimetre => 1e-2,
        Unit::Millimetre => 1e-3,
        Unit::Degree => DEGREE,
        Unit::MetrePerSecond | Unit::RadianPerSecond => 1.0,
        Unit::CentimetrePerSecond => 1e-2,
        Unit::MillimetrePerSecond => 1e-3,
        Unit::DegreePerSecond => DEGREE,
        Unit::MetrePerSecondSquared | Unit::RadianPerSecondSquared => 1.0,
        Unit::CentimetrePerSecondSquared => 1e-2,
        Unit::MillimetrePerSecondSquared => 1e-3,
        Unit::DegreePerSecondSquared => DEGREE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use taskc_lang::units::UNITS;

    #[test]
    fn every_unit_has_a_kind_and_a_positive_factor() {
        for &(_, unit) in UNITS {
            let _ = kind(unit);
            assert!(si_factor(unit) > 0.0);
        }
        assert_eq!(si_factor(Unit::Degree) * 180.0, std::f64::consts::PI);
        assert_eq!(
            kind(Unit::MetrePerSecondSquared).family(),
            Some(Family::Linear)
        );
    }
}

/// A duration written on the command line (`200`, `200 steps`, `5 s`, `500 ms`) as a whole
/// number of steps of `dt` seconds, as a task file's durations are read.
pub fn parse_steps(text: &str, dt: f64) -> Result<usize, String> {
    use taskc_lang::Value;
    let value = taskc_lang::dsl::parser::parse_value(text.trim()).map_err(|_| {
        format!("`{text}` is not a duration: write steps (`200`) or a time (`5 s`)")
    })?;
    let Value::Number(number) = value.node else {
        return Err(format!(
            "`{text}` is not a duration: write steps (`200`) or a time (`5 s`)"
        ));
    };
    let steps = match number.unit.map(|unit| unit.node) {
        None => number.value,
        Some(unit) => match kind(unit) {
            Kind::Steps => number.value,
            Kind::Time => number.value * si_factor(unit) / dt,
            other => {
                return Err(format!(
                    "`{text}` is {}, not a duration: write steps or a time",
                    other.describe()
                ));
            }
        },
    };
    let rounded = steps.round();
    if !(rounded >= 0.0 && (steps - rounded).abs() <= 1e-9 * steps.abs().max(1.0)) {
        return Err(format!(
            "`{text}` is {steps} steps of {dt} s: give a whole number of steps, or a multiple of dt"
        ));
    }
    if rounded > taskc_runtime::caps::MAX_STEPS as f64 {
        return Err(format!(
            "`{text}` is {rounded} steps, more than the {} taskc plans over",
            taskc_runtime::caps::MAX_STEPS
        ));
    }
    Ok(rounded as usize)
}

#[cfg(test)]
mod parse_tests {
    use super::*;

    #[test]
    fn durations_on_the_command_line_take_steps_or_times() {
        assert_eq!(parse_steps("200", 0.1), Ok(200));
        assert_eq!(parse_steps("200 steps", 0.1), Ok(200));
        assert_eq!(parse_steps("5 s", 0.1), Ok(50));
        assert_eq!(parse_steps("500 ms", 0.1), Ok(5));
        assert!(
            parse_steps("0.05 s", 0.1)
                .unwrap_err()
                .contains("whole number")
        );
        assert!(
            parse_steps("5 m", 0.1)
                .unwrap_err()
                .contains("not a duration")
        );
        assert!(parse_steps("1e9", 0.1).unwrap_err().contains("more than"));
        assert!(parse_steps("-3", 0.1).is_err());
        assert!(parse_steps("five", 0.1).is_err());
    }
}
