//! What a designer edits a vehicle by: attributes of a window in real units, measured on
//! positions (the written, projected ones for a variant; the recorded ones for a training
//! window). One definition each, used by the probes fitted beside a model's PCA, the goal
//! solver, `pita generate`'s provenance, the app and the evaluation.
//!
//! | attribute | unit | definition |
//! |---|---|---|
//! | `speed` | m/s | mean speed: the length of the path through every 5th position (0.2 s apart, so that per-frame jitter does not lengthen it) over the window's duration |
//! | `offset` | m | mean signed lateral offset from the centre line of the ring lanelet under each frame, over the frames in the ring (positive to the left of travel, so towards the inside of a counter-clockwise ring); undefined with fewer than 5 frames in the ring |
//! | `arrival` | s | time from the window's start at which the vehicle crosses an entry line (across the approach lanelet 3 m before it joins the ring; interpolated between frames); undefined for a window that does not enter |
//! | `decel` | m/s² | peak braking of the 1 s-averaged motion: speeds from chords over ±0.48 s, their change over ±0.48 s (0 if it never brakes) |
//! | `lat-accel` | m/s² | peak \|v θ̇\| of the same 1 s-averaged motion (θ the chords' direction) |
//! | `exit` | arm | the arm it leaves the ring by: after its last frame on a ring lanelet, the first position ≥ 5 m further along its path on the lanelets after an exit (the arm's compass name from the ring's centre); undefined for a window that is never in the ring or does not leave it |
//!
//! Why averaged over 1 s: recorded positions carry centimetre noise, and a three-point
//! second difference of them reads tens of m/s²; peaks of 1 s averages are what a
//! designer means by "braking harder" (ISO 15622 averages jerk over 1 s for the same
//! reason).

pub mod roundabout;

use crate::geometry::P2;
use crate::kbm::DT;

pub use roundabout::{Arm, Gate, Roundabout};

/// A continuous attribute of a window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Attribute {
    Speed,
    Offset,
    Arrival,
    Decel,
    LatAccel,
}

/// Every continuous attribute, in the order files and tables list them.
pub const CONTINUOUS: [Attribute; 5] = [
    Attribute::Speed,
    Attribute::Offset,
    Attribute::Arrival,
    Attribute::Decel,
    Attribute::LatAccel,
];

/// Half-width of the chords of the 1 s-averaged motion (frames).
pub const CHORD: usize = 12;

/// Frames between the points whose path length gives `speed`.
pub const SPEED_STEP: usize = 5;

/// Fewest frames in the ring for `offset` to be defined.
pub const MIN_RING_FRAMES: usize = 5;

impl Attribute {
    /// The name in files, flags and the app (`lat-accel`).
    pub fn name(self) -> &'static str {
        match self {
            Attribute::Speed => "speed",
            Attribute::Offset => "offset",
            Attribute::Arrival => "arrival",
            Attribute::Decel => "decel",
            Attribute::LatAccel => "lat-accel",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            Attribute::Speed => "m/s",
            Attribute::Offset => "m",
            Attribute::Arrival => "s",
            Attribute::Decel | Attribute::LatAccel => "m/s²",
        }
    }

    /// One line for a designer.
    pub fn description(self) -> &'static str {
        match self {
            Attribute::Speed => "mean speed over the window",
            Attribute::Offset => "mean lateral offset from the ring lane's centre (+ left)",
            Attribute::Arrival => "time at which it enters the ring",
            Attribute::Decel => "peak braking (1 s average)",
            Attribute::LatAccel => "peak lateral acceleration (1 s average)",
        }
    }

    /// Pairs that physics couples: commanding one moves the other by construction, so
    /// neither is held while the other is edited (a faster approach arrives earlier).
    pub fn coupled(self, other: Attribute) -> bool {
        use Attribute::*;
        matches!(
            (self, other),
            (Speed, Arrival) | (Arrival, Speed) | (Speed, LatAccel) | (LatAccel, Speed)
        )
    }

    /// Attributes of timing, not of the path: a command of one retimes the same path, so
    /// the solver keeps the path where it was (a faster car on the same lanes).
    pub fn keeps_path(self) -> bool {
        matches!(
            self,
            Attribute::Speed | Attribute::Arrival | Attribute::Decel
        )
    }

    /// The values it can take in a window of `duration` s: speeds and peak magnitudes are
    /// not negative, an arrival lies within the window. A command outside is refused.
    pub fn range(self, duration: f64) -> (f64, f64) {
        match self {
            Attribute::Speed | Attribute::Decel | Attribute::LatAccel => (0.0, f64::INFINITY),
            Attribute::Offset => (f64::NEG_INFINITY, f64::INFINITY),
            Attribute::Arrival => (0.0, duration),
        }
    }

    /// Index in [`CONTINUOUS`].
    pub fn index(self) -> usize {
        CONTINUOUS.iter().position(|a| *a == self).unwrap_or(0)
    }
}

impl std::fmt::Display for Attribute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Attribute {
    type Err = String;
    fn from_str(s: &str) -> Result<Attribute, String> {
        let t = s.trim().to_ascii_lowercase().replace('_', "-");
        CONTINUOUS
            .iter()
            .copied()
            .find(|a| a.name() == t || (t == "lat" && *a == Attribute::LatAccel))
            .ok_or_else(|| {
                format!(
                    "unknown attribute {s:?}: expected one of {}, or exit",
                    CONTINUOUS.map(|a| a.name()).join(", ")
                )
            })
    }
}

impl serde::Serialize for Attribute {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Attribute {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Attribute, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// The attributes of one window.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Values {
    pub speed: f64,
    pub offset: Option<f64>,
    pub arrival: Option<f64>,
    pub decel: f64,
    pub lat_accel: f64,
    /// The exit arm's name.
    pub exit: Option<String>,
    /// The exit arm's index in [`Roundabout::arms`] (not written).
    #[serde(skip)]
    pub exit_arm: Option<usize>,
}

impl Values {
    /// The value of a continuous attribute, where defined.
    pub fn get(&self, a: Attribute) -> Option<f64> {
        match a {
            Attribute::Speed => Some(self.speed),
            Attribute::Offset => self.offset,
            Attribute::Arrival => self.arrival,
            Attribute::Decel => Some(self.decel),
            Attribute::LatAccel => Some(self.lat_accel),
        }
    }

    /// All continuous values in [`CONTINUOUS`] order.
    pub fn continuous(&self) -> [Option<f64>; 5] {
        CONTINUOUS.map(|a| self.get(a))
    }
}

/// The attributes of positions `xy` (scene frame, one per 25 Hz frame) on `road`.
pub fn measure(road: &Roundabout, xy: &[P2]) -> Values {
    let n = xy.len();
    let duration = (n.saturating_sub(1)) as f64 * DT;
    // Through every 5th frame (0.2 s) and the last: per-frame jitter (recording noise, a
    // raw decode's) would lengthen a frame-by-frame path.
    let mut length = 0.0;
    let mut prev = xy.first().copied();
    for (k, p) in xy.iter().enumerate() {
        if k % SPEED_STEP == 0 || k + 1 == n {
            if let Some(q) = prev {
                length += (p[0] - q[0]).hypot(p[1] - q[1]);
            }
            prev = Some(*p);
        }
    }
    let speed = if duration > 0.0 {
        length / duration
    } else {
        0.0
    };
    let (decel, lat_accel) = averaged_peaks(xy);

    let mut sum = 0.0;
    let mut count = 0usize;
    for p in xy {
        if let Some(i) = road.ring_lanelet_at(*p) {
            sum += road.lateral(i, *p);
            count += 1;
        }
    }
    let offset = (count >= MIN_RING_FRAMES).then(|| sum / count as f64);

    let arrival = arrival(road, xy);
    let exit_arm = exit_of(road, xy);
    Values {
        speed,
        offset,
        arrival,
        decel,
        lat_accel,
        exit: exit_arm.map(|a| road.arms[a].name.clone()),
        exit_arm,
    }
}

/// `arrival` alone (s from the window's start): when `xy` first crosses one of the ring's
/// entry lines; None if it never does.
pub fn arrival(road: &Roundabout, xy: &[P2]) -> Option<f64> {
    xy.windows(2).enumerate().find_map(|(k, w)| {
        road.entries
            .iter()
            .filter_map(|g| roundabout::crossing(g, w[0], w[1]))
            .reduce(f64::min)
            .map(|t| (k as f64 + t) * DT)
    })
}

/// The arm a window leaves the ring by: after its last frame in the ring, the first
/// position at least [`EXIT_TRAVEL`] further along its path that lies on an exit arm's
/// lanelets (where the exit has parted from the ring's continuation).
fn exit_of(road: &Roundabout, xy: &[P2]) -> Option<usize> {
    let last = xy
        .iter()
        .rposition(|p| road.ring_lanelet_at(*p).is_some())?;
    let mut travel = 0.0;
    for w in xy[last..].windows(2) {
        travel += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if travel >= EXIT_TRAVEL {
            if let Some(a) = road.arm_at(w[1]) {
                return Some(a);
            }
        }
    }
    None
}

/// How far past its last frame in the ring a window must be on an exit arm (m).
pub const EXIT_TRAVEL: f64 = 5.0;

/// Peak braking and peak |lateral acceleration| of the 1 s-averaged motion (m/s²).
pub fn averaged_peaks(xy: &[P2]) -> (f64, f64) {
    let n = xy.len();
    let h = CHORD;
    if n < 4 * h + 1 {
        return (0.0, 0.0);
    }
    let span = 2.0 * h as f64 * DT;
    // Chord speeds and directions at frames h..n-h.
    let mut v = vec![0.0; n];
    let mut th = vec![0.0; n];
    for k in h..n - h {
        let d = [xy[k + h][0] - xy[k - h][0], xy[k + h][1] - xy[k - h][1]];
        v[k] = d[0].hypot(d[1]) / span;
        th[k] = d[1].atan2(d[0]);
    }
    let mut decel: f64 = 0.0;
    let mut lat: f64 = 0.0;
    for k in 2 * h..n - 2 * h {
        let a = (v[k + h] - v[k - h]) / span;
        decel = decel.max(-a);
        let dth = crate::geometry::wrap_pi(th[k + h] - th[k - h]) / span;
        lat = lat.max((v[k] * dth).abs());
    }
    (decel, lat)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road() -> Roundabout {
        Roundabout::new(&crate::map::builtin("DEU_Neuweiler-1").unwrap())
    }

    #[test]
    fn names_parse_back() {
        for a in CONTINUOUS {
            assert_eq!(a.name().parse::<Attribute>(), Ok(a));
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                format!("\"{}\"", a.name())
            );
        }
        assert_eq!("lat_accel".parse::<Attribute>(), Ok(Attribute::LatAccel));
        let e = "speeed".parse::<Attribute>().unwrap_err();
        assert!(
            e.contains("speed, offset, arrival, decel, lat-accel"),
            "{e}"
        );
    }

    #[test]
    fn straight_constant_speed_and_a_stop() {
        // 8 m/s east for 14 s, far from any map: speed 8, no braking, no lateral.
        let r = road();
        let xy: Vec<P2> = (0..350).map(|k| [1e4 + 8.0 * k as f64 * DT, 1e4]).collect();
        let v = measure(&r, &xy);
        assert!((v.speed - 8.0).abs() < 1e-9, "{v:?}");
        assert!(v.decel < 1e-9 && v.lat_accel < 1e-9, "{v:?}");
        assert_eq!((v.offset, v.arrival, v.exit.as_deref()), (None, None, None));
        // Braking at 3 m/s² from 10 m/s to a stop (3.33 s), then standing.
        let mut x = 0.0;
        let mut s = 10.0f64;
        let xy: Vec<P2> = (0..350)
            .map(|_| {
                let p = [x, 0.0];
                x += s * DT;
                s = (s - 3.0 * DT).max(0.0);
                p
            })
            .collect();
        let (d, l) = averaged_peaks(&xy);
        assert!((d - 3.0).abs() < 0.05, "{d}");
        assert!(l < 1e-9);
        // A circle of radius 20 m at 6 m/s: lateral acceleration v²/r = 1.8.
        let xy: Vec<P2> = (0..350)
            .map(|k| {
                let a = 6.0 * k as f64 * DT / 20.0;
                [20.0 * a.cos(), 20.0 * a.sin()]
            })
            .collect();
        let (_, l) = averaged_peaks(&xy);
        assert!((l - 1.8).abs() < 0.02, "{l}");
    }

    #[test]
    fn the_bundled_maps_have_a_ring_gates_and_arms() {
        for name in [
            "DEU_Neuweiler-1",
            "DEU_Kackertstrasse-1",
            "DEU_Thiergarten-1",
        ] {
            let r = Roundabout::new(&crate::map::builtin(name).unwrap());
            assert!(r.ring.len() >= 4, "{name}: ring {:?}", r.ring);
            assert!(r.entries.len() >= 3, "{name}: {} entries", r.entries.len());
            assert!(r.exits.len() >= 3, "{name}: {} exits", r.exits.len());
            assert!(r.arms.len() >= 3, "{name}: arms {:?}", r.arms);
            let names: std::collections::HashSet<_> = r.arms.iter().map(|a| &a.name).collect();
            assert_eq!(names.len(), r.arms.len(), "{name}: arm names are unique");
        }
    }
}
