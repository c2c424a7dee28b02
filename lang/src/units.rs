//! Unit symbols as they are written after a number: `0.1 s`, `45 deg`, `0.5 m/s`.
//!
//! This module only knows how units are spelled. What a unit measures and its factor to SI
//! are meaning, owned by `taskc-compiler`.

/// A unit symbol the task language accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    Second,
    Millisecond,
    Minute,
    Step,
    Metre,
    Centimetre,
    Millimetre,
    Radian,
    Degree,
    MetrePerSecond,
    CentimetrePerSecond,
    MillimetrePerSecond,
    RadianPerSecond,
    DegreePerSecond,
    MetrePerSecondSquared,
    CentimetrePerSecondSquared,
    MillimetrePerSecondSquared,
    RadianPerSecondSquared,
    DegreePerSecondSquared,
}

/// Every unit with the symbol it is written as. `steps` also accepts `step` on input.
pub const UNITS: &[(&str, Unit)] = &[
    ("s", Unit::Second),
    ("ms", Unit::Millisecond),
    ("min", Unit::Minute),
    ("steps", Unit::Step),
    ("m", Unit::Metre),
    ("cm", Unit::Centimetre),
    ("mm", Unit::Millimetre),
    ("rad", Unit::Radian),
    ("deg", Unit::Degree),
    ("m/s", Unit::MetrePerSecond),
    ("cm/s", Unit::CentimetrePerSecond),
    ("mm/s", Unit::MillimetrePerSecond),
    ("rad/s", Unit::RadianPerSecond),
    ("deg/s", Unit::DegreePerSecond),
    ("m/s^2", Unit::MetrePerSecondSquared),
    ("cm/s^2", Unit::CentimetrePerSecondSquared),
    ("mm/s^2", Unit::MillimetrePerSecondSquared),
    ("rad/s^2", Unit::RadianPerSecondSquared),
    ("deg/s^2", Unit::DegreePerSecondSquared),
];

impl Unit {
    /// Looks a written symbol up.
    pub fn from_symbol(symbol: &str) -> Option<Unit> {
        if symbol == "step" {
            return Some(Unit::Step);
        }
        UNITS
            .iter()
            .find(|(written, _)| *written == symbol)
            .map(|&(_, unit)| unit)
    }

    /// The unit a misspelt symbol most likely means: common long forms first (`sec`,
    /// `meters`, `degrees`), then the closest symbol.
    pub fn suggest(written: &str) -> Option<&'static str> {
        const ALIASES: &[(&[&str], &str)] = &[
            (&["sec", "secs", "second", "seconds"], "s"),
            (&["msec", "msecs", "millisecond", "milliseconds"], "ms"),
            (&["minute", "minutes", "mins"], "min"),
            (&["meter", "meters", "metre", "metres"], "m"),
            (
                &["centimeter", "centimeters", "centimetre", "centimetres"],
                "cm",
            ),
            (
                &["millimeter", "millimeters", "millimetre", "millimetres"],
                "mm",
            ),
            (&["degree", "degrees", "degs"], "deg"),
            (&["radian", "radians", "rads"], "rad"),
            (&["mps", "m/sec"], "m/s"),
            (&["m/s2", "m/s/s"], "m/s^2"),
        ];
        let lower = written.to_ascii_lowercase();
        for (spellings, symbol) in ALIASES {
            if spellings.contains(&lower.as_str()) {
                return Some(symbol);
            }
        }
        let symbols = UNITS.iter().map(|(symbol, _)| *symbol);
        let best = crate::errors::suggest(written, symbols)?;
        UNITS
            .iter()
            .map(|(symbol, _)| *symbol)
            .find(|symbol| *symbol == best)
    }

    /// The canonical spelling, as the formatter writes it.
    pub fn symbol(self) -> &'static str {
        UNITS
            .iter()
            .find(|&&(_, unit)| unit == self)
            .map_or("?", |&(symbol, _)| symbol)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_symbol_round_trips() {
        for &(symbol, unit) in UNITS {
            assert_eq!(Unit::from_symbol(symbol), Some(unit));
            assert_eq!(unit.symbol(), symbol);
        }
        assert_eq!(Unit::from_symbol("step"), Some(Unit::Step));
        assert_eq!(Unit::from_symbol("parsec"), None);
        assert_eq!(Unit::suggest("sec"), Some("s"));
        assert_eq!(Unit::suggest("Meters"), Some("m"));
        assert_eq!(Unit::suggest("rad/sec"), Some("rad/s"));
    }
}
