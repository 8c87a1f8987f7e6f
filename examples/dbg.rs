use pita::dataset::round;
use pita::kbm::{invert_positions, DT};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let rec = round::read_recording(std::path::Path::new(&a[1]), 0).unwrap();
    let mut lat_hits = 0; let mut brake_hits = 0;
    for t in &rec.tracks {
        let xy: Vec<[f64; 2]> = t.frames.x.iter().zip(&t.frames.y).map(|(x, y)| [*x, *y]).collect();
        let sc = invert_positions(&xy, DT);
        let mut lastp = 0;
        for (i, (s, c)) in sc.states.iter().zip(&sc.controls).enumerate() {
            let lat = s.v * s.v * c.kappa.abs();
            if s.v >= 2.0 && lat > 3.5 && i > lastp + 25 && lat_hits < 15 {
                println!("LAT track {} frame {} i {}/{} v {:.2} k {:.3} lat {:.2} at ({:.1},{:.1})", t.meta.track_id, t.frames.frame[i], i, t.frames.len(), s.v, c.kappa, lat, s.x, s.y);
                lastp = i; lat_hits += 1;
            }
            if c.a < -6.0 && i > lastp + 25 && brake_hits < 15 {
                println!("BRAKE track {} frame {} i {}/{} v {:.2} a {:.2} at ({:.1},{:.1})", t.meta.track_id, t.frames.frame[i], i, t.frames.len(), s.v, c.a, s.x, s.y);
                lastp = i; brake_hits += 1;
            }
        }
    }
}
