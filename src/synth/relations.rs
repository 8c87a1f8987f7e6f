//! How pairs of routes relate in space, precomputed once per map: where one route runs on
//! top of another (shared stretches, for car following) and where they come close without
//! sharing (merge approaches and crossings, for yielding).

use crate::geometry::{wrap_pi, Path};

/// A stretch where route `a` runs on route `b`: for s_b in [b0, b0 + (a1 − a0)],
/// the same place on `a` is s_a = a0 + (s_b − b0).
#[derive(Debug, Clone, Copy)]
pub struct Shared {
    pub a0: f64,
    pub a1: f64,
    pub b0: f64,
}

/// What kind of conflict a zone is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZoneKind {
    /// Route `a` joins route `b` (or the reverse); `a_yields` tells who gives way.
    Merge { a_yields: bool },
    /// The routes cross; first come, first served.
    Cross,
    /// The routes cross where one is on a lane of higher rank (the ring): the other
    /// gives way with gap acceptance.
    Priority { a_yields: bool },
}

/// A conflict zone: [a0, a1] on route `a` and [b0, b1] on route `b`.
#[derive(Debug, Clone, Copy)]
pub struct Zone {
    pub a0: f64,
    pub a1: f64,
    pub b0: f64,
    pub b1: f64,
    pub kind: ZoneKind,
}

/// Relations of one ordered route pair.
#[derive(Debug, Clone, Default)]
pub struct PairRel {
    pub shared: Vec<Shared>,
    pub zones: Vec<Zone>,
}

/// Relations of every ordered route pair, indexed `a * n + b`.
#[derive(Debug, Clone)]
pub struct Relations {
    n: usize,
    rel: Vec<PairRel>,
    /// Per route, where its first give-way zone starts (∞ when it never gives way).
    first_yield: Vec<f64>,
}

/// Paths closer than this (m) and aligned run on the same lane.
const SHARED_DIST: f64 = 0.8;
const SHARED_ANGLE: f64 = 0.35;
/// Paths closer than this (m) can put two vehicle boxes into contact.
const CONFLICT_DIST: f64 = 2.8;
const SAMPLE: f64 = 1.0;

#[derive(Clone, Copy, PartialEq)]
enum Label {
    Far,
    Near,
    Shared,
}

impl Relations {
    /// Precomputes the relations of all route pairs.
    /// `rank(route, s)` is the right-of-way rank of the lane a route is on at `s`: at a
    /// merge the higher rank goes first (ties: whoever turns less).
    /// `lanelet(route, s)` is the lanelet a route is on at `s`: two routes on the same
    /// lanelet share it even where their smoothed paths differ by a metre or two.
    pub fn new(
        paths: &[&Path],
        rank: &dyn Fn(usize, f64) -> usize,
        lanelet: &dyn Fn(usize, f64) -> u64,
    ) -> Relations {
        let n = paths.len();
        let mut rel = vec![PairRel::default(); n * n];
        let bbox: Vec<([f64; 2], [f64; 2])> = paths
            .iter()
            .map(|p| {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for q in &p.pts {
                    lo = [lo[0].min(q[0]), lo[1].min(q[1])];
                    hi = [hi[0].max(q[0]), hi[1].max(q[1])];
                }
                (lo, hi)
            })
            .collect();
        for a in 0..n {
            rel[a * n + a].shared.push(Shared {
                a0: 0.0,
                a1: paths[a].length(),
                b0: 0.0,
            });
            for b in (a + 1)..n {
                let (la, ha) = bbox[a];
                let (lb, hb) = bbox[b];
                let m = CONFLICT_DIST;
                if la[0] > hb[0] + m || lb[0] > ha[0] + m || la[1] > hb[1] + m || lb[1] > ha[1] + m
                {
                    continue;
                }
                // One computation per unordered pair, mirrored, so that both vehicles of a
                // pair agree on where their zone starts and ends.
                let ab = pair(
                    paths[a],
                    paths[b],
                    &|s| rank(a, s),
                    &|s| rank(b, s),
                    &|sa, sb| lanelet(a, sa) == lanelet(b, sb),
                );
                let ba = PairRel {
                    shared: ab
                        .shared
                        .iter()
                        .map(|s| Shared {
                            a0: s.b0,
                            a1: s.b0 + (s.a1 - s.a0),
                            b0: s.a0,
                        })
                        .collect(),
                    zones: ab
                        .zones
                        .iter()
                        .map(|z| Zone {
                            a0: z.b0,
                            a1: z.b1,
                            b0: z.a0,
                            b1: z.a1,
                            kind: match z.kind {
                                ZoneKind::Merge { a_yields } => ZoneKind::Merge {
                                    a_yields: !a_yields,
                                },
                                ZoneKind::Cross => ZoneKind::Cross,
                                ZoneKind::Priority { a_yields } => ZoneKind::Priority {
                                    a_yields: !a_yields,
                                },
                            },
                        })
                        .collect(),
                };
                rel[a * n + b] = ab;
                rel[b * n + a] = ba;
            }
        }
        let first_yield = (0..n)
            .map(|a| {
                (0..n)
                    .flat_map(|b| rel[a * n + b].zones.iter())
                    .filter(|z| !matches!(z.kind, ZoneKind::Merge { a_yields: false }))
                    .map(|z| z.a0)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        Relations {
            n,
            rel,
            first_yield,
        }
    }

    /// Arc length on route `a` where it may first have to give way (∞ if never).
    pub fn first_yield(&self, a: usize) -> f64 {
        self.first_yield[a]
    }

    /// Relations of route `a` with route `b`.
    pub fn get(&self, a: usize, b: usize) -> &PairRel {
        &self.rel[a * self.n + b]
    }
}

fn heading_change(p: &Path, s0: f64, s1: f64) -> f64 {
    let (_, h0, _) = p.sample(s0);
    let (_, h1, _) = p.sample(s1);
    (h1 - h0).abs()
}

fn pair(
    a: &Path,
    b: &Path,
    rank_a: &dyn Fn(f64) -> usize,
    rank_b: &dyn Fn(f64) -> usize,
    same_lanelet: &dyn Fn(f64, f64) -> bool,
) -> PairRel {
    let na = (a.length() / SAMPLE).floor() as usize + 1;
    let mut labels = Vec::with_capacity(na);
    let mut sb = Vec::with_capacity(na);
    let mut sa = Vec::with_capacity(na);
    let mut angle = Vec::with_capacity(na);
    for k in 0..na {
        let s = (k as f64 * SAMPLE).min(a.length());
        let (p, h, _) = a.sample(s);
        let pr = b.project(p, 0.0, f64::INFINITY);
        let d = pr.dist2.sqrt();
        let (_, hb, _) = b.sample(pr.s);
        let dang = wrap_pi(h - hb).abs();
        // A foot point clamped to b's end is not a real neighbour along b.
        let at_end = pr.s <= 1e-6 || pr.s >= b.length() - 1e-6;
        let same = d < CONFLICT_DIST && dang < SHARED_ANGLE && same_lanelet(s, pr.s);
        let lab = if (same || d < SHARED_DIST && dang < SHARED_ANGLE) && !at_end {
            Label::Shared
        } else if d < CONFLICT_DIST {
            Label::Near
        } else {
            Label::Far
        };
        labels.push(lab);
        sa.push(s);
        sb.push(pr.s);
        angle.push(dang);
    }
    let mut out = PairRel::default();
    let mut k = 0;
    while k < na {
        let lab = labels[k];
        let start = k;
        while k < na && labels[k] == lab {
            k += 1;
        }
        let end = k - 1;
        match lab {
            Label::Far => {}
            Label::Shared => {
                if end > start {
                    out.shared.push(Shared {
                        a0: sa[start],
                        a1: sa[end],
                        b0: sb[start],
                    });
                }
            }
            Label::Near => {
                let prev = (start > 0).then(|| labels[start - 1]);
                let next = (k < na).then(|| labels[k]);
                let (b0, b1) = (start..=end).fold((f64::INFINITY, f64::NEG_INFINITY), |acc, i| {
                    (acc.0.min(sb[i]), acc.1.max(sb[i]))
                });
                // Side by side, same or opposite direction (an arm's entry and exit
                // lanes): no conflict, each keeps to its lane.
                let parallel =
                    (start..=end).all(|i| angle[i] < 0.3 || angle[i] > std::f64::consts::PI - 0.3);
                if next == Some(Label::Shared) && prev != Some(Label::Shared) {
                    // The lane reached from fewer entries gives way (approach vs ring);
                    // on equal rank, whoever turns more over the approach.
                    let (ra, rb) = (rank_a(sa[start]), rank_b(b0));
                    let a_yields = if ra != rb {
                        ra < rb
                    } else {
                        let ca = heading_change(a, sa[start] - 5.0, sa[end] + 5.0);
                        let cb = heading_change(b, b0 - 5.0, b1 + 5.0);
                        ca > cb
                    };
                    out.zones.push(Zone {
                        a0: sa[start],
                        a1: sa[end] + SAMPLE,
                        b0,
                        b1: b1 + SAMPLE,
                        kind: ZoneKind::Merge { a_yields },
                    });
                } else if prev != Some(Label::Shared) && next != Some(Label::Shared) && !parallel {
                    let (ra, rb) = (rank_a(sa[start]), rank_b(b0));
                    out.zones.push(Zone {
                        a0: sa[start],
                        a1: sa[end] + SAMPLE,
                        b0,
                        b1: b1 + SAMPLE,
                        kind: if ra == rb {
                            ZoneKind::Cross
                        } else {
                            ZoneKind::Priority { a_yields: ra < rb }
                        },
                    });
                }
            }
        }
    }
    out
}
