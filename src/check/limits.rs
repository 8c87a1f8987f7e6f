//! Vehicle limit profiles per class, in two tiers: **aggressive** (possible, beyond normal
//! driving: where edge cases live) and **infeasible** (beyond what the vehicle can do).
//!
//! Defaults come from published parameters: CommonRoad's vehicle models (friction-limited
//! a_max = 11.5 m/s², steering rate ≤ 0.4 rad/s, top speeds), the EU turning circle of
//! Directive 96/53/EC (12.5 m outer radius for trucks and buses) and typical cars' 10–11 m
//! turning circles, rollover thresholds of heavy vehicles (≈ 0.35–0.5 g), and comfort limits
//! of normal driving (ISO 15622: ≤ 2 m/s² accelerating, ≤ 3.5 m/s² braking; jerk ≤ 2.5
//! m/s³). Every number can be replaced from a JSON file ([`Limits::from_json`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::dataset::Class;

/// Thresholds on the magnitude of one quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Above this: aggressive.
    pub aggressive: f64,
    /// Above this: infeasible.
    pub infeasible: f64,
}

const fn b(aggressive: f64, infeasible: f64) -> Bounds {
    Bounds {
        aggressive,
        infeasible,
    }
}

/// The limits of one vehicle class (SI units; magnitudes).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitProfile {
    /// Speed (m/s).
    pub speed: Bounds,
    /// Longitudinal acceleration, speeding up (m/s²).
    pub acceleration: Bounds,
    /// Longitudinal deceleration, braking (m/s², positive).
    pub braking: Bounds,
    /// |κ| (1/m): the inverse of the turning radius.
    pub curvature: Bounds,
    /// |dκ/dt| (1/(m·s)): how fast the steering turns.
    pub curvature_rate: Bounds,
    /// v²|κ| (m/s²).
    pub lateral_acceleration: Bounds,
    /// √(a_lon² + a_lat²) (m/s²): the friction circle.
    pub combined_acceleration: Bounds,
    /// |da_lon/dt| (m/s³).
    pub jerk: Bounds,
    /// Curvature limits apply above this speed (m/s): below it, κ = θ̇ / v of a measured
    /// track is noise, and a standing vehicle may turn its wheels freely.
    pub min_speed_for_curvature: f64,
}

impl LimitProfile {
    /// Passenger car: CommonRoad's BMW 320i (vehicle 2: a_max 11.5 m/s², v_max 50.8 m/s,
    /// wheelbase 2.578 m, steering rate 0.4 rad/s, i.e. κ̇ ≈ 0.16 1/(m·s) near straight
    /// ahead); an 11 m curb-to-curb turning circle puts the rear axle's centre on ≥ 4 m
    /// (κ ≤ 0.25 1/m); emergency steering (≈ 1 rad/s at the road wheels) reaches κ̇ ≈ 0.5.
    pub const CAR: LimitProfile = LimitProfile {
        speed: b(16.7, 50.8),
        acceleration: b(3.0, 11.5),
        braking: b(4.0, 11.5),
        curvature: b(0.18, 0.25),
        curvature_rate: b(0.2, 0.6),
        lateral_acceleration: b(4.0, 11.5),
        combined_acceleration: b(5.0, 11.5),
        jerk: b(5.0, 60.0),
        min_speed_for_curvature: 2.0,
    };

    /// Van: CommonRoad's VW Vanagon (vehicle 3: wheelbase 2.87 m), a 12 m turning circle
    /// (rear axle on ≥ 5 m), a higher centre of gravity than a car.
    pub const VAN: LimitProfile = LimitProfile {
        speed: b(16.7, 41.7),
        acceleration: b(2.5, 8.0),
        braking: b(4.0, 10.0),
        curvature: b(0.15, 0.2),
        curvature_rate: b(0.18, 0.5),
        lateral_acceleration: b(3.5, 8.0),
        combined_acceleration: b(4.5, 10.0),
        jerk: b(5.0, 50.0),
        min_speed_for_curvature: 2.0,
    };

    /// Truck: CommonRoad's semi-trailer truck (vehicle 4); the EU's 12.5 m outer turning
    /// radius puts the rear axle's centre of a 12 m rigid vehicle on ≈ 7–8 m (κ ≤ 0.14
    /// 1/m); a rollover threshold near 0.35 g.
    pub const TRUCK: LimitProfile = LimitProfile {
        speed: b(13.9, 25.0),
        acceleration: b(1.5, 3.0),
        braking: b(3.0, 7.0),
        curvature: b(0.1, 0.14),
        curvature_rate: b(0.1, 0.3),
        lateral_acceleration: b(2.0, 3.5),
        combined_acceleration: b(3.0, 7.0),
        jerk: b(3.0, 30.0),
        min_speed_for_curvature: 2.0,
    };

    /// Bus: the EU 12.5 m outer turning radius (as the truck's), standing passengers
    /// (comfort limits near 1.5 m/s²), a rollover threshold near 0.5 g.
    pub const BUS: LimitProfile = LimitProfile {
        speed: b(13.9, 28.0),
        acceleration: b(1.5, 2.5),
        braking: b(2.5, 7.0),
        curvature: b(0.1, 0.14),
        curvature_rate: b(0.1, 0.3),
        lateral_acceleration: b(2.0, 5.0),
        combined_acceleration: b(2.5, 7.0),
        jerk: b(2.5, 30.0),
        min_speed_for_curvature: 2.0,
    };
}

/// Limit profiles by class name (`car`, `van`, `truck`, `bus`); trailers take the truck's,
/// motorcycles the car's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub profiles: BTreeMap<String, LimitProfile>,
}

impl Default for Limits {
    fn default() -> Self {
        let profiles = [
            ("car", LimitProfile::CAR),
            ("van", LimitProfile::VAN),
            ("truck", LimitProfile::TRUCK),
            ("bus", LimitProfile::BUS),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        Limits { profiles }
    }
}

/// A limits file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum LimitsError {
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
    #[error("{path}: {class}.{field}: {message}")]
    Invalid {
        path: String,
        class: String,
        field: String,
        message: String,
    },
}

impl Limits {
    /// The profile for a class (None for pedestrians and bicycles, which have none).
    pub fn profile(&self, class: Class) -> Option<&LimitProfile> {
        let key = match class {
            Class::Car | Class::Motorcycle => "car",
            Class::Van => "van",
            Class::Truck | Class::Trailer => "truck",
            Class::Bus => "bus",
            Class::Bicycle | Class::Pedestrian => return None,
        };
        self.profiles.get(key)
    }

    /// The defaults with the classes and fields given in JSON text replaced, e.g.
    /// `{"car": {"speed": {"aggressive": 13.9, "infeasible": 50.8}}}`. `path` names the
    /// source in errors.
    pub fn from_json(text: &str, path: &str) -> Result<Limits, LimitsError> {
        let user: serde_json::Value = crate::fsutil::parse_json(text.as_bytes(), Path::new(path))?;
        Limits::from_value(user, path)
    }

    /// [`Limits::from_json`] of parsed JSON.
    fn from_value(user: serde_json::Value, path: &str) -> Result<Limits, LimitsError> {
        let mut base = serde_json::to_value(Limits::default().profiles).expect("serialises");
        let invalid = |class: &str, field: &str, message: String| LimitsError::Invalid {
            path: path.to_string(),
            class: class.to_string(),
            field: field.to_string(),
            message,
        };
        let Some(obj) = user.as_object() else {
            return Err(invalid("", "", "expected an object of classes".into()));
        };
        for (class, fields) in obj {
            let Some(target) = base.get_mut(class) else {
                return Err(invalid(
                    class,
                    "",
                    "unknown class (car, van, truck, bus)".into(),
                ));
            };
            merge(target, fields);
        }
        let profiles: BTreeMap<String, LimitProfile> =
            serde_json::from_value(base).map_err(|e| invalid("", "", e.to_string()))?;
        for (class, p) in &profiles {
            for (field, bd) in p.named_bounds() {
                let ok = bd.aggressive.is_finite()
                    && bd.infeasible.is_finite()
                    && bd.aggressive > 0.0
                    && bd.aggressive <= bd.infeasible;
                if !ok {
                    return Err(invalid(
                        class,
                        field,
                        format!(
                            "need 0 < aggressive ≤ infeasible, got {} and {}",
                            bd.aggressive, bd.infeasible
                        ),
                    ));
                }
            }
        }
        Ok(Limits { profiles })
    }

    /// Reads [`Limits::from_json`] from a file.
    pub fn load(path: &Path) -> Result<Limits, LimitsError> {
        let user: serde_json::Value = crate::fsutil::read_json(path)?;
        Limits::from_value(user, &path.display().to_string())
    }
}

impl LimitProfile {
    /// Every bounded quantity with its field name.
    pub fn named_bounds(&self) -> [(&'static str, Bounds); 8] {
        [
            ("speed", self.speed),
            ("acceleration", self.acceleration),
            ("braking", self.braking),
            ("curvature", self.curvature),
            ("curvature_rate", self.curvature_rate),
            ("lateral_acceleration", self.lateral_acceleration),
            ("combined_acceleration", self.combined_acceleration),
            ("jerk", self.jerk),
        ]
    }
}

/// Deep merge of JSON objects: `over`'s leaves replace `base`'s.
fn merge(base: &mut serde_json::Value, over: &serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_overrides_one_field_and_names_bad_ones() {
        let l = Limits::from_json(r#"{"car": {"speed": {"aggressive": 13.9}}}"#, "l.json").unwrap();
        let car = l.profile(Class::Car).unwrap();
        assert_eq!(car.speed, b(13.9, 50.8));
        assert_eq!(car.braking, LimitProfile::CAR.braking);
        assert_eq!(l.profile(Class::Trailer), Some(&LimitProfile::TRUCK));
        assert_eq!(l.profile(Class::Pedestrian), None);

        let e = Limits::from_json(r#"{"car": {"sped": {"aggressive": 1}}}"#, "l.json");
        assert!(e.unwrap_err().to_string().contains("sped"));
        let e = Limits::from_json(r#"{"tank": {}}"#, "l.json").unwrap_err();
        assert!(e.to_string().contains("l.json: tank"), "{e}");
        let e = Limits::from_json(
            r#"{"bus": {"jerk": {"aggressive": 9, "infeasible": 3}}}"#,
            "l.json",
        );
        assert!(e.unwrap_err().to_string().contains("bus.jerk"));
        let e = Limits::from_json("{\n  \"car\": [", "l.json").unwrap_err();
        assert!(e.to_string().starts_with("l.json: line 2"), "{e}");
    }

    #[test]
    fn defaults_are_ordered() {
        for (class, p) in Limits::default().profiles {
            for (f, bd) in p.named_bounds() {
                assert!(
                    0.0 < bd.aggressive && bd.aggressive < bd.infeasible,
                    "{class}.{f}"
                );
            }
        }
    }
}
