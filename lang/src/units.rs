//! Units of measure: every quantity in a mission carries one, and checks compare dimensions
//! before anything is lowered to SI values.

use std::fmt;

use crate::{ast::Quantity, ir::Sensor};

/// A physical dimension as exponents of length, mass, time and plane angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dim {
    pub length: i8,
    pub mass: i8,
    pub time: i8,
    pub angle: i8,
}

impl Dim {
    pub const NONE: Dim = Dim::new(0, 0, 0, 0);
    pub const LENGTH: Dim = Dim::new(1, 0, 0, 0);
    pub const TIME: Dim = Dim::new(0, 0, 1, 0);
    pub const VELOCITY: Dim = Dim::new(1, 0, -1, 0);
    pub const ACCELERATION: Dim = Dim::new(1, 0, -2, 0);
    pub const ANGLE: Dim = Dim::new(0, 0, 0, 1);
    pub const ANGULAR_VELOCITY: Dim = Dim::new(0, 0, -1, 1);
    pub const ANGULAR_ACCELERATION: Dim = Dim::new(0, 0, -2, 1);
    pub const FORCE: Dim = Dim::new(1, 1, -2, 0);
    pub const TORQUE: Dim = Dim::new(2, 1, -2, 0);
    pub const MASS: Dim = Dim::new(0, 1, 0, 0);

    pub const fn new(length: i8, mass: i8, time: i8, angle: i8) -> Self {
        Dim {
            length,
            mass,
            time,
            angle,
        }
    }

    /// A unit of this dimension to suggest in a hint.
    pub fn example_unit(self) -> Option<&'static str> {
        UNITS.iter().find(|u| u.dim == self).map(|u| u.name)
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let named = [
            (Dim::NONE, "a plain number"),
            (Dim::LENGTH, "a length"),
            (Dim::TIME, "a time"),
            (Dim::VELOCITY, "a velocity"),
            (Dim::ACCELERATION, "an acceleration"),
            (Dim::ANGLE, "an angle"),
            (Dim::ANGULAR_VELOCITY, "an angular velocity"),
            (Dim::ANGULAR_ACCELERATION, "an angular acceleration"),
            (Dim::FORCE, "a force"),
            (Dim::TORQUE, "a torque"),
            (Dim::MASS, "a mass"),
        ];
        match named.iter().find(|(d, _)| d == self) {
            Some((_, name)) => f.write_str(name),
            None => write!(
                f,
                "m^{} kg^{} s^{} rad^{}",
                self.length, self.mass, self.time, self.angle
            ),
        }
    }
}

/// A unit: its spelling, its dimension and the factor that takes it to SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub dim: Dim,
    pub to_si: f64,
}

const fn unit(name: &'static str, dim: Dim, to_si: f64) -> Unit {
    Unit { name, dim, to_si }
}

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Every unit the language knows. The first unit of each dimension is the one hints suggest.
pub const UNITS: &[Unit] = &[
    unit("m", Dim::LENGTH, 1.0),
    unit("cm", Dim::LENGTH, 1e-2),
    unit("mm", Dim::LENGTH, 1e-3),
    unit("s", Dim::TIME, 1.0),
    unit("ms", Dim::TIME, 1e-3),
    unit("m/s", Dim::VELOCITY, 1.0),
    unit("cm/s", Dim::VELOCITY, 1e-2),
    unit("mm/s", Dim::VELOCITY, 1e-3),
    unit("m/s2", Dim::ACCELERATION, 1.0),
    unit("m/s^2", Dim::ACCELERATION, 1.0),
    unit("m/s²", Dim::ACCELERATION, 1.0),
    unit("rad", Dim::ANGLE, 1.0),
    unit("deg", Dim::ANGLE, DEG),
    unit("rad/s", Dim::ANGULAR_VELOCITY, 1.0),
    unit("deg/s", Dim::ANGULAR_VELOCITY, DEG),
    unit("rad/s2", Dim::ANGULAR_ACCELERATION, 1.0),
    unit("deg/s2", Dim::ANGULAR_ACCELERATION, DEG),
    unit("N", Dim::FORCE, 1.0),
    unit("N·m", Dim::TORQUE, 1.0),
    unit("N*m", Dim::TORQUE, 1.0),
    unit("Nm", Dim::TORQUE, 1.0),
    unit("kg", Dim::MASS, 1.0),
    unit("g", Dim::MASS, 1e-3),
];

pub fn lookup(name: &str) -> Option<Unit> {
    // Hashed once: every quantity of a mission is looked up, most of them several times.
    static BY_NAME: std::sync::OnceLock<
        std::collections::HashMap<&'static str, Unit, crate::name::FxBuild>,
    > = std::sync::OnceLock::new();
    BY_NAME
        .get_or_init(|| {
            let mut map = std::collections::HashMap::default();
            for u in UNITS {
                // The first of a spelling counts, as a search through the table found it.
                map.entry(u.name).or_insert(*u);
            }
            map
        })
        .get(name)
        .copied()
}

/// The value in SI units and its dimension; `None` if the unit is unknown.
pub fn si_value(q: &Quantity) -> Option<(f64, Dim)> {
    match &q.unit {
        None => Some((q.value, Dim::NONE)),
        Some(u) => lookup(&u.node).map(|u| (q.value * u.to_si, u.dim)),
    }
}

/// The dimension of a sensor's values.
pub fn sensor_dim(s: Sensor) -> Dim {
    match s {
        Sensor::Elapsed => Dim::TIME,
        Sensor::Error
        | Sensor::TrackingError
        | Sensor::Distance
        | Sensor::SurfaceDistance
        | Sensor::TipMargin => Dim::LENGTH,
        Sensor::Manipulability | Sensor::Alpha | Sensor::SlipMargin => Dim::NONE,
        Sensor::Force => Dim::FORCE,
        Sensor::Margin | Sensor::OrientationError => Dim::ANGLE,
    }
}

/// A `carry`'s centre of mass in the tool frame, SI (the tool point when not given; a
/// coordinate that is missing or has no SI value counts as 0: the checks report it).
pub(crate) fn carry_com_si(c: &crate::ast::Carry) -> [f64; 3] {
    let coords = c.at.as_ref().map_or(&[][..], |p| &p.coords[..]);
    std::array::from_fn(|i| coords.get(i).and_then(si_value).map_or(0.0, |v| v.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_to_si() {
        let mm = lookup("mm").expect("mm is known");
        assert_eq!(mm.dim, Dim::LENGTH);
        assert!((250.0 * mm.to_si - 0.25).abs() < 1e-15);
        let deg = lookup("deg").expect("deg is known");
        assert!((180.0 * deg.to_si - std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(lookup("m/s²").map(|u| u.dim), Some(Dim::ACCELERATION));
        assert_eq!(lookup("furlong"), None);
    }

    #[test]
    fn every_dimension_has_a_name_and_hint() {
        for u in UNITS {
            assert!(
                !u.dim.to_string().starts_with("m^"),
                "{} has no name",
                u.name
            );
            assert!(u.dim.example_unit().is_some());
        }
    }
}
