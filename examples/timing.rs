use probecut::partition::{Domain, EnergyGrid, median_cut};
use probecut::probe::read::{LayoutChoice, read_probe};
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(64);
    rayon::ThreadPoolBuilder::new().build_global().ok();
    rayon::broadcast(|_| ());
    for _ in 0..3 {
        let t = Instant::now();
        let (probe, _) = read_probe(path.as_ref(), LayoutChoice::Auto).unwrap();
        let td = t.elapsed();
        let t = Instant::now();
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let tg = t.elapsed();
        let t = Instant::now();
        let p = median_cut(&grid, n);
        let tc = t.elapsed();
        let t = Instant::now();
        let sums = probecut::lights::region_sums(&grid, &p.regions);
        let ts = t.elapsed();
        let t = Instant::now();

        let tp = t.elapsed();
        println!("decode {:?} grid {:?} cut {:?} sums {:?} power {:?} ({})", td, tg, tc, ts, tp, sums.len());
    }
}
