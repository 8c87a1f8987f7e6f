//! The built-in rounD maps: parsing, the location mapping and its override, routing.

use std::collections::HashSet;

use pita::map::{self, LaneletMap, MapCatalog, RouteOptions, Turn};

fn all_maps() -> Vec<LaneletMap> {
    (0..3)
        .map(|l| MapCatalog::default().load(l).expect("built-in map loads"))
        .collect()
}

#[test]
fn location_ids_map_to_the_commonroad_names() {
    assert_eq!(map::site(0).unwrap().map_name, "DEU_Neuweiler-1");
    assert_eq!(map::site(1).unwrap().map_name, "DEU_Kackertstrasse-1");
    assert_eq!(map::site(2).unwrap().map_name, "DEU_Thiergarten-1");
    assert!(map::site(3).is_none());
    assert_eq!(map::site_by_name("thiergarten").unwrap().location_id, 2);
    assert_eq!(map::site_by_name("1").unwrap().location_id, 1);
}

#[test]
fn every_map_parses_with_bounds_and_drivable_lanelets() {
    for m in all_maps() {
        assert!(
            m.lanelets.len() >= 80,
            "{}: {} lanelets",
            m.name,
            m.lanelets.len()
        );
        let drivable = m.lanelets.iter().filter(|l| l.is_drivable()).count();
        assert!(drivable >= 40, "{}: {drivable} drivable", m.name);
        for l in &m.lanelets {
            assert!(
                l.left.len() >= 2 && l.right.len() >= 2,
                "lanelet {} bounds",
                l.id
            );
            for s in l.successors.iter().chain(&l.predecessors) {
                assert!(
                    m.get(*s).is_some(),
                    "{}: dangling reference {s} kept",
                    m.name
                );
            }
        }
        let (lo, hi) = m.bounds();
        assert!(
            hi[0] - lo[0] > 50.0 && hi[1] - lo[1] > 50.0,
            "{}: bounds {lo:?} {hi:?}",
            m.name
        );
    }
}

#[test]
fn adjacency_walks_terminate_on_every_lanelet() {
    // The maps contain cyclic adjacency (a is left of b is left of a); the walk across
    // lanes must stop and never list a lanelet twice.
    for m in all_maps() {
        for l in &m.lanelets {
            let across = m.lanes_across(l.id);
            let set: HashSet<u64> = across.iter().copied().collect();
            assert_eq!(
                set.len(),
                across.len(),
                "{}: lanelet {} repeats",
                m.name,
                l.id
            );
            assert!(across.len() <= m.lanelets.len());
        }
    }
}

#[test]
fn routes_go_from_entries_to_exits_with_several_turn_kinds() {
    for m in all_maps() {
        let routes = m.routes(&RouteOptions::default());
        assert!(routes.len() >= 12, "{}: {} routes", m.name, routes.len());
        let entries: HashSet<u64> = routes.iter().map(|r| r.entry()).collect();
        assert!(entries.len() >= 3, "{}: {} entries", m.name, entries.len());
        let turns: HashSet<Turn> = routes.iter().map(|r| r.turn).collect();
        for t in [Turn::Right, Turn::Straight, Turn::Left] {
            assert!(turns.contains(&t), "{}: no {t:?} route", m.name);
        }
        for r in &routes {
            // Consecutive lanelets are successors of each other.
            for w in r.lanelets.windows(2) {
                assert!(
                    m.get(w[0]).unwrap().successors.contains(&w[1]),
                    "{}: {w:?}",
                    m.name
                );
            }
            // The path stays on drivable lanes and is smooth enough to drive.
            let mut s = 0.0;
            while s < r.path.length() {
                let (p, _, k) = r.path.sample(s);
                assert!(
                    m.on_drivable(p, 0.6),
                    "{}: route {:?} leaves the road at {p:?}",
                    m.name,
                    r.lanelets
                );
                assert!(k.abs() < 0.35, "{}: curvature {k} at s {s}", m.name);
                s += 2.0;
            }
        }
    }
}

#[test]
fn stacked_map_quirk_is_not_routed() {
    // Thiergarten's lanelets 48→49 lie on top of the approach 51→52 and join nothing.
    let m = MapCatalog::default().load(2).unwrap();
    let routes = m.routes(&RouteOptions::default());
    assert!(routes.iter().all(|r| !r.lanelets.contains(&48)));
    assert!(routes.iter().any(|r| r.lanelets.contains(&51)));
}

#[test]
fn map_config_overrides_a_location() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("maps.json");
    // Location 0 served by the Thiergarten map, by built-in name.
    std::fs::write(&cfg, r#"{"0": "DEU_Thiergarten-1"}"#).unwrap();
    let cat = MapCatalog::with_overrides(&cfg).unwrap();
    assert_eq!(
        cat.load(0).unwrap().name,
        MapCatalog::default().load(2).unwrap().name
    );
    // A file path that does not exist is an error naming it.
    std::fs::write(&cfg, r#"{"1": "no/such/map.xml"}"#).unwrap();
    let err = MapCatalog::with_overrides(&cfg)
        .and_then(|c| c.load(1))
        .expect_err("missing map file");
    assert!(format!("{err}").contains("no/such/map.xml"), "{err}");
}

#[test]
fn malformed_map_xml_is_an_error_not_a_panic() {
    for bad in [
        "",
        "<commonRoad><lanelet id=\"1\"><leftBound>",
        "not xml at all <<<",
    ] {
        let r = map::parse_lanelet_xml(bad, "bad.xml");
        if let Err(e) = &r {
            assert!(format!("{e}").contains("bad.xml"), "{e}");
        } else {
            assert!(r.unwrap().lanelets.is_empty());
        }
    }
}
