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
