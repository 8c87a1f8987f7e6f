use pita::synth::{routes_for, relations::Relations};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let loc: u32 = a[1].parse().unwrap();
    let m = pita::map::MapCatalog::default().load(loc).unwrap();
    let routes = routes_for(&m);
    let paths: Vec<&pita::geometry::Path> = routes.iter().map(|r| &r.path).collect();
    let reach = m.entry_reach_counts();
    let rank = |r: usize, s: f64| reach.get(&routes[r].route.lanelet_at(s)).copied().unwrap_or(0);
    let lanelet = |r: usize, s: f64| routes[r].route.lanelet_at(s);
    let rel = Relations::new(&paths, &rank, &lanelet);
    for i in 2..a.len() { let r: usize = a[i].parse().unwrap(); println!("route {r}: {:?}", routes[r].route.lanelets.iter().map(|id| { let l = m.get(*id).unwrap(); format!("{id} {:?} len {:.0} w {:.1} succ {:?}", l.types, l.length(), l.start_width(), l.successors) }).collect::<Vec<_>>()); }
    for i in 2..a.len() { for j in 2..a.len() { if i==j {continue}
        let (x, y): (usize, usize) = (a[i].parse().unwrap(), a[j].parse().unwrap());
        let p = rel.get(x, y);
        println!("{x} vs {y}: len {:.1}/{:.1} turn {:?}/{:?} entry {}/{}", routes[x].path.length(), routes[y].path.length(), routes[x].turn, routes[y].turn, routes[x].entry, routes[y].entry);
        for s in &p.shared { println!("  shared a {:.1}-{:.1} b0 {:.1}", s.a0, s.a1, s.b0); }
        for z in &p.zones { println!("  zone {:?} a {:.1}-{:.1} b {:.1}-{:.1}", z.kind, z.a0, z.a1, z.b0, z.b1); }
        // closest approach profile
        let pa = &routes[x].path; let pb = &routes[y].path;
        let mut s = 0.0; while s < pa.length() { let (p,_,_) = pa.sample(s); let pr = pb.project(p, 0.0, f64::INFINITY); let d = pr.dist2.sqrt(); if d < 3.0 { print!("{s:.0}:{d:.1} "); } s += 2.0; } println!();
    }}
}
#[allow(dead_code)]
fn _x() {}
