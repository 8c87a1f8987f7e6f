//! The body of each road-user class: the one size table that the synthesizer, the check
//! (contacts, distances, TTC, PET) and both exporters share.
//!
//! rounD writes width = length = 0 for pedestrians and bicycles (drone annotation gives
//! them no box), so a body for them has to come from somewhere else:
//! - **Pedestrian**: a circle of radius 0.35 m, the shape the CommonRoad rounD converter
//!   (`commonroad/dataset-converters`, `inD`/`rounD` module) gives pedestrians (about the
//!   0.5 × 0.5 m shoulder-width square used before, whose corners reach 0.354 m).
//! - **Bicycle** (with its rider): 1.8 m × 0.6 m, an upright bicycle's length and
//!   handlebar width (the "design cyclist" of road design guides, e.g. the German ERA 2010:
//!   1.9 m × 0.6 m; 1.8 m is a common adult bicycle).
//!
//! Vehicles keep their recorded box; a vehicle without one (0 × 0) gets a typical box of
//! its class so that it still has a body.

use super::Class;
use crate::geometry::{Obb, P2};

/// Radius of a pedestrian's circle (m).
pub const PEDESTRIAN_RADIUS: f64 = 0.35;
/// Length and width of a bicycle with its rider (m).
pub const BICYCLE_SIZE: (f64, f64) = (1.8, 0.6);

/// The 2-D shape of a road user, centred on its position and turned with its heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Body {
    /// An oriented rectangle: length along the heading, width across (m).
    Rect { length: f64, width: f64 },
    /// A circle (m).
    Circle { radius: f64 },
}

impl Body {
    /// The body of a road user of `class` whose recorded box is `length` × `width`
    /// (zero or missing for rounD's VRUs).
    pub fn of(class: Class, length: f64, width: f64) -> Body {
        let known = length > 0.05 && width > 0.05;
        match class {
            Class::Pedestrian => Body::Circle {
                radius: PEDESTRIAN_RADIUS,
            },
            Class::Bicycle if !known => Body::Rect {
                length: BICYCLE_SIZE.0,
                width: BICYCLE_SIZE.1,
            },
            _ if known => Body::Rect { length, width },
            Class::Motorcycle => Body::Rect {
                length: 2.2,
                width: 0.8,
            },
            _ => Body::Rect {
                length: 4.5,
                width: 1.8,
            },
        }
    }

    /// Length and width of the body's box (a circle's is its diameter twice).
    pub fn extent(&self) -> (f64, f64) {
        match *self {
            Body::Rect { length, width } => (length, width),
            Body::Circle { radius } => (2.0 * radius, 2.0 * radius),
        }
    }

    /// Radius of the circumscribed circle.
    pub fn radius(&self) -> f64 {
        match *self {
            Body::Rect { length, width } => 0.5 * length.hypot(width),
            Body::Circle { radius } => radius,
        }
    }

    /// The body placed at `center` with `heading` (rad).
    pub fn at(&self, center: P2, heading: f64) -> Footprint {
        match *self {
            Body::Rect { length, width } => Footprint::Rect(Obb {
                center,
                heading,
                length,
                width,
            }),
            Body::Circle { radius } => Footprint::Circle { center, radius },
        }
    }
}

/// A body at a place: what overlap tests compare.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    Rect(Obb),
    Circle { center: P2, radius: f64 },
}

impl Footprint {
    /// Centre of the footprint.
    pub fn center(&self) -> P2 {
        match self {
            Footprint::Rect(b) => b.center,
            Footprint::Circle { center, .. } => *center,
        }
    }

    /// Radius of the circumscribed circle.
    pub fn radius(&self) -> f64 {
        match self {
            Footprint::Rect(b) => b.radius(),
            Footprint::Circle { radius, .. } => *radius,
        }
    }

    /// True when the two footprints overlap by more than `tol` metres (rectangles: along
    /// every separating axis; with a circle: centre distance short of contact by `tol`).
    pub fn overlaps(&self, other: &Footprint, tol: f64) -> bool {
        match (self, other) {
            (Footprint::Rect(a), Footprint::Rect(b)) => a.overlaps(b, tol),
            (Footprint::Rect(b), Footprint::Circle { center, radius })
            | (Footprint::Circle { center, radius }, Footprint::Rect(b)) => {
                point_obb_distance(*center, b) < radius - tol
            }
            (
                Footprint::Circle {
                    center: a,
                    radius: ra,
                },
                Footprint::Circle {
                    center: b,
                    radius: rb,
                },
            ) => crate::geometry::dist(*a, *b) < ra + rb - tol,
        }
    }
}

/// Distance from `p` to the rectangle `b` (0 inside).
pub fn point_obb_distance(p: P2, b: &Obb) -> f64 {
    let (s, c) = b.heading.sin_cos();
    let (dx, dy) = (p[0] - b.center[0], p[1] - b.center[1]);
    let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
    let ex = (u.abs() - b.length / 2.0).max(0.0);
    let ey = (v.abs() - b.width / 2.0).max(0.0);
    ex.hypot(ey)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vrus_get_the_table_vehicles_keep_their_box() {
        assert_eq!(
            Body::of(Class::Pedestrian, 0.0, 0.0),
            Body::Circle { radius: 0.35 }
        );
        assert_eq!(
            Body::of(Class::Bicycle, 0.0, 0.0),
            Body::Rect {
                length: 1.8,
                width: 0.6
            }
        );
        assert_eq!(
            Body::of(Class::Car, 4.2, 1.8),
            Body::Rect {
                length: 4.2,
                width: 1.8
            }
        );
        assert_eq!(Body::of(Class::Pedestrian, 0.0, 0.0).extent(), (0.7, 0.7));
    }

    #[test]
    fn circle_against_rectangle() {
        let car = Body::of(Class::Car, 4.0, 2.0).at([0.0, 0.0], 0.0);
        let ped = |x: f64, y: f64| Body::of(Class::Pedestrian, 0.0, 0.0).at([x, y], 0.0);
        assert!(car.overlaps(&ped(2.3, 0.0), 0.0)); // 0.3 m from the front face
        assert!(!car.overlaps(&ped(2.4, 0.0), 0.0)); // 0.4 m: clear
                                                     // Near a corner the distance is Euclidean: (2.2, 1.2) is 0.283 m from (2, 1).
        assert!(car.overlaps(&ped(2.2, 1.2), 0.0));
        assert!(!car.overlaps(&ped(2.3, 1.3), 0.0)); // 0.424 m
        assert!(ped(0.0, 0.0).overlaps(&ped(0.69, 0.0), 0.0));
        assert!(!ped(0.0, 0.0).overlaps(&ped(0.71, 0.0), 0.0));
    }
}
