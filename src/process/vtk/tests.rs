//! Unit tests of `vtk`.

use super::*;
use std::f64::consts::PI;
use vtkio::model::{Attribute, DataSet, Piece, PolyDataPiece, VertexNumbers};

const R: f64 = 0.020;
const H: f64 = 0.040;

fn read_vtp(path: &Path) -> PolyDataPiece {
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::PolyData { mut pieces, .. } = vtk.data else {
        panic!("{} is not polydata", path.display());
    };
    assert_eq!(pieces.len(), 1);
    match pieces.remove(0) {
        Piece::Inline(p) => *p,
        _ => panic!("piece not inline"),
    }
}

fn array(attrs: &[Attribute], name: &str) -> Vec<f64> {
    for a in attrs {
        if let Attribute::DataArray(d) = a {
            if d.name == name {
                return d.data.clone().cast_into::<f64>().unwrap();
            }
        }
    }
    panic!("no array {name}");
}

fn points(p: &PolyDataPiece) -> Vec<[f64; 3]> {
    let v = p.points.clone().cast_into::<f64>().unwrap();
    v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn cells(t: &Option<VertexNumbers>) -> Vec<Vec<usize>> {
    match t {
        None => Vec::new(),
        Some(VertexNumbers::XML {
            connectivity,
            offsets,
        }) => {
            let mut start = 0;
            offsets
                .iter()
                .map(|&e| {
                    let c = connectivity[start..e as usize]
                        .iter()
                        .map(|&i| i as usize)
                        .collect();
                    start = e as usize;
                    c
                })
                .collect()
        }
        Some(other) => panic!("unexpected topology {other:?}"),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

struct Balls {
    pos: Vec<[f64; 3]>,
    radius: Vec<f64>,
    vel: Vec<[f64; 3]>,
    omega: Vec<[f64; 3]>,
    force: Vec<[f64; 3]>,
}

fn balls(n: usize, seed: u64) -> Balls {
    // Deterministic values of realistic magnitude (5 mm balls in the 40 mm chamber).
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut u = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut v3 = |scale: f64| [0, 1, 2].map(|_| scale * (2.0 * u() - 1.0));
    let pos = (0..n)
        .map(|_| {
            let p = v3(0.0175);
            [p[0], p[1], 0.02 + p[2]]
        })
        .collect();
    let vel = (0..n).map(|_| v3(0.5)).collect();
    let omega = (0..n).map(|_| v3(200.0)).collect();
    let force = (0..n).map(|_| v3(0.05)).collect();
    let radius = (0..n).map(|i| 0.0025 + 1e-6 * i as f64).collect();
    Balls {
        pos,
        radius,
        vel,
        omega,
        force,
    }
}

fn frame(b: &Balls, t: f64, step: u64, cz: f64, vz: f64) -> BallsFrame<'_> {
    BallsFrame {
        time_s: t,
        step,
        chamber_z_m: cz,
        chamber_vz_m_per_s: vz,
        pos_m: &b.pos,
        radius_m: &b.radius,
        vel_m_per_s: &b.vel,
        omega_rad_per_s: &b.omega,
        force_n: &b.force,
    }
}

/// A centre disc, a ring of 4 sectors, a full ring: 6 bins.
fn disc_map() -> DiscCells {
    let mut bins = vec![DiscBin {
        r_inner_m: 0.0,
        r_outer_m: 0.005,
        theta_lo_rad: 0.0,
        theta_hi_rad: TAU,
    }];
    for k in 0..4 {
        bins.push(DiscBin {
            r_inner_m: 0.005,
            r_outer_m: 0.012,
            theta_lo_rad: -PI + k as f64 * PI / 2.0,
            theta_hi_rad: -PI + (k + 1) as f64 * PI / 2.0,
        });
    }
    bins.push(DiscBin {
        r_inner_m: 0.012,
        r_outer_m: R,
        theta_lo_rad: 0.0,
        theta_hi_rad: TAU,
    });
    let mut d = DiscCells::new(bins);
    d.push_values("impacts_per_s", vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
    d.push_values("stress_peak_mean_mpa", vec![1.5, 2.5, 3.5, 4.5, 5.5, 6.5]);
    d
}

fn xml_datasets(path: &Path, parent: &str) -> Vec<Vec<(String, String)>> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "VTKFile");
    let holder = root
        .children()
        .find(|n| n.has_tag_name(parent))
        .unwrap_or_else(|| panic!("no <{parent}> in {}", path.display()));
    holder
        .children()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| {
            n.attributes()
                .map(|a| (a.name().to_string(), a.value().to_string()))
                .collect()
        })
        .collect()
}

fn attr<'a>(a: &'a [(String, String)], key: &str) -> Option<&'a str> {
    a.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// The multiblock of one frame: three named blocks, files next to it (the substrate's
/// only when a disc map was given). Returns the balls', chamber's and substrate's files.
fn check_multiblock(vtm: &Path, dir: &Path, with_disc: bool) -> [Option<PathBuf>; 3] {
    let blocks = xml_datasets(vtm, "vtkMultiBlockDataSet");
    let names: Vec<_> = blocks.iter().map(|a| attr(a, "name").unwrap()).collect();
    assert_eq!(names, ["balls", "chamber", "substrate"]);
    let file = |i: usize| attr(&blocks[i], "file").map(|f| dir.join(f));
    assert_eq!(file(2).is_some(), with_disc);
    [file(0), file(1), file(2)]
}

/// Balls: points in the lab frame (chamber at `cz`, moving at `vz`) with their arrays.
fn check_balls(path: &Path, b: &Balls, cz: f64, vz: f64) {
    let p = read_vtp(path);
    let pts = points(&p);
    assert_eq!(pts.len(), 5);
    assert_eq!(cells(&p.verts), (0..5).map(|i| vec![i]).collect::<Vec<_>>());
    assert!(p.polys.is_none() || cells(&p.polys).is_empty());
    let radius = array(&p.data.point, "radius");
    let vel = array(&p.data.point, "velocity");
    let omega = array(&p.data.point, "angular_velocity");
    let force = array(&p.data.point, "force");
    let id = array(&p.data.point, "id");
    for i in 0..5 {
        let want = [b.pos[i][0], b.pos[i][1], b.pos[i][2] + cz];
        for c in 0..3 {
            assert!(close(pts[i][c], want[c], 1e-8), "pos {i} {c}");
            assert!(close(omega[3 * i + c], b.omega[i][c], 1e-8));
            assert!(close(force[3 * i + c], b.force[i][c], 1e-8));
        }
        assert!(close(vel[3 * i], b.vel[i][0], 1e-8));
        assert!(close(vel[3 * i + 2], b.vel[i][2] + vz, 1e-8));
        assert!(close(radius[i], b.radius[i], 1e-8));
        assert_eq!(id[i], i as f64);
    }
}

/// Chamber: closed surface at its lab position (bottom at `cz`).
fn check_chamber(path: &Path, cz: f64) {
    let c = read_vtp(path);
    let cpts = points(&c);
    let polys = cells(&c.polys);
    assert_eq!(cpts.len(), 2 * CHAMBER_SEGMENTS);
    assert_eq!(polys.len(), CHAMBER_SEGMENTS + 2);
    assert!(polys[..CHAMBER_SEGMENTS].iter().all(|q| q.len() == 4));
    assert_eq!(polys[CHAMBER_SEGMENTS].len(), CHAMBER_SEGMENTS);
    let part = array(&c.data.cell, "part");
    assert_eq!(&part[CHAMBER_SEGMENTS..], &[1.0, 2.0]);
    for q in &cpts {
        assert!(close(q[0].hypot(q[1]), R, 1e-8));
        assert!(close(q[2], cz, 1e-8) || close(q[2], cz + H, 1e-8));
    }
    assert_closed(&polys);
}

/// Closed: every edge is shared by exactly two polygons.
fn assert_closed(polys: &[Vec<usize>]) {
    let mut edges = std::collections::HashMap::new();
    for poly in polys {
        for j in 0..poly.len() {
            let (a, e) = (poly[j], poly[(j + 1) % poly.len()]);
            *edges.entry((a.min(e), a.max(e))).or_insert(0) += 1;
        }
    }
    assert!(edges.values().all(|&n| n == 2));
}

/// Substrate: one triangle strip per bin on the top wall (at `cz + H`), carrying its
/// values.
fn check_substrate(path: &Path, map: &DiscCells, cz: f64) {
    let s = read_vtp(path);
    let spts = points(&s);
    assert!(s.polys.is_none() || cells(&s.polys).is_empty());
    let strips = cells(&s.strips);
    assert_eq!(strips.len(), map.bins.len());
    let bin = array(&s.data.cell, "bin");
    assert_eq!(bin, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    let imp = array(&s.data.cell, "impacts_per_s");
    let stress = array(&s.data.cell, "stress_peak_mean_mpa");
    let area = array(&s.data.cell, "area_m2");
    assert_eq!(imp, map.values[0].1);
    assert_eq!(stress, map.values[1].1);
    for (c, strip) in strips.iter().enumerate() {
        let bb = map.bins[c];
        assert!(close(area[c], bb.area_m2(), 1e-8));
        check_strip(&spts, strip, &bb, c, cz);
    }
}

/// One bin's strip `c`: its points inside the bin's sector on the top wall, and its
/// area the sector's.
fn check_strip(spts: &[[f64; 3]], strip: &[usize], bb: &DiscBin, c: usize, cz: f64) {
    let span = bb.theta_hi_rad - bb.theta_lo_rad;
    for &i in strip {
        let p = spts[i];
        assert!(close(p[2], cz + H, 1e-8));
        let r = p[0].hypot(p[1]);
        assert!(r <= bb.r_outer_m * (1.0 + 1e-8));
        assert!(r >= bb.r_inner_m * (1.0 - 1e-8));
        if r > 0.0 && span < TAU {
            let a = (p[1].atan2(p[0]) - bb.theta_lo_rad).rem_euclid(TAU);
            assert!(a <= span + 1e-9 || a >= TAU - 1e-9, "bin {c} angle {a}");
        }
    }
    // Unsigned triangle areas, as VTK sums them: no overlap, no hole covered, the
    // strip's area is the sector's.
    let tri = |k: usize| {
        let (p, q, r) = (spts[strip[k]], spts[strip[k + 1]], spts[strip[k + 2]]);
        0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))
    };
    let total: f64 = (0..strip.len() - 2).map(|k| tri(k).abs()).sum();
    let rel = total / bb.area_m2() - 1.0;
    assert!(rel.abs() < 5e-3, "bin {c}: strip area off by {rel}");
    assert!(tri(0) < 0.0, "bin {c}: first triangle does not face -z");
}

/// The collection lists every frame, in order, with its exact time.
fn check_collection(pvd: &Path, dir: &Path, times: &[f64]) {
    let sets = xml_datasets(pvd, "Collection");
    assert_eq!(sets.len(), 3);
    let ts: Vec<f64> = sets
        .iter()
        .map(|a| attr(a, "timestep").unwrap().parse().unwrap())
        .collect();
    assert_eq!(ts, times);
    assert!(ts.windows(2).all(|w| w[1] > w[0]));
    for (k, a) in sets.iter().enumerate() {
        assert_eq!(attr(a, "file").unwrap(), format!("run_{k:06}.vtm"));
        assert!(dir.join(attr(a, "file").unwrap()).is_file());
    }
}

/// Nothing non-finite anywhere; no temp files left.
fn assert_clean(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "{name}");
        let text = std::fs::read_to_string(e.path()).unwrap().to_lowercase();
        assert!(!text.contains("nan") && !text.contains("inf"), "{name}");
    }
}

#[test]
fn frames_read_back_with_vtkio() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("vtk");
    let mut series = VtkSeries::new(&dir, "run").unwrap();
    let chamber = ChamberGeometry {
        radius_m: R,
        height_m: H,
    };
    let map = disc_map();
    let b = balls(5, 1);
    let times = [0.25, 0.2525, 0.255];
    let (amp, f) = (0.8e-3, 50.0);
    for (k, &t) in times.iter().enumerate() {
        let w = TAU * f;
        let (cz, vz) = (amp * (w * t).sin(), amp * w * (w * t).cos());
        let disc = (k < 2).then_some(&map);
        let vtm = series
            .write_frame(&frame(&b, t, 1000 * k as u64, cz, vz), &chamber, disc)
            .unwrap();
        assert_eq!(vtm, dir.join(format!("run_{k:06}.vtm")));
        let [balls_file, chamber_file, substrate_file] =
            check_multiblock(&vtm, &dir, disc.is_some());
        check_balls(&balls_file.unwrap(), &b, cz, vz);
        check_chamber(&chamber_file.unwrap(), cz);
        if let Some(path) = substrate_file {
            check_substrate(&path, &map, cz);
        }
    }
    let pvd = series.finish().unwrap();
    assert_eq!(pvd, dir.join("run.pvd"));
    check_collection(&pvd, &dir, &times);
    assert_eq!(series.frames().len(), 3);
    assert_clean(&dir);
}

#[test]
fn refuses_non_finite_and_inconsistent_input() {
    let tmp = tempfile::tempdir().unwrap();
    let mut series = VtkSeries::new(tmp.path(), "bad").unwrap();
    let chamber = ChamberGeometry {
        radius_m: R,
        height_m: H,
    };
    let map = disc_map();
    let good = balls(3, 2);
    series
        .write_frame(&frame(&good, 0.1, 1, 0.0, 0.0), &chamber, Some(&map))
        .unwrap();
    let files_before = std::fs::read_dir(tmp.path()).unwrap().count();

    let check = |r: io::Result<PathBuf>, needle: &str| {
        let e = r.expect_err(needle);
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{e}");
        assert!(e.to_string().contains(needle), "{e} lacks {needle}");
    };
    let mut b = balls(3, 2);
    b.pos[1][2] = f64::NAN;
    check(
        series.write_frame(&frame(&b, 0.2, 2, 0.0, 0.0), &chamber, None),
        "pos_m[1][2]",
    );
    let mut b = balls(3, 2);
    b.radius[2] = f64::INFINITY;
    check(
        series.write_frame(&frame(&b, 0.2, 2, 0.0, 0.0), &chamber, None),
        "radius_m[2]",
    );
    let mut b = balls(3, 2);
    b.force[0][0] = f64::NEG_INFINITY;
    check(
        series.write_frame(&frame(&b, 0.2, 2, 0.0, 0.0), &chamber, None),
        "force_n[0][0]",
    );
    let mut b = balls(3, 2);
    b.omega.pop();
    check(
        series.write_frame(&frame(&b, 0.2, 2, 0.0, 0.0), &chamber, None),
        "omega_rad_per_s",
    );
    check(
        series.write_frame(&frame(&good, f64::NAN, 2, 0.0, 0.0), &chamber, None),
        "time_s",
    );
    check(
        series.write_frame(&frame(&good, 0.2, 2, f64::NAN, 0.0), &chamber, None),
        "chamber_z_m",
    );
    check(
        series.write_frame(&frame(&good, 0.2, 2, 0.0, f64::INFINITY), &chamber, None),
        "chamber_vz_m_per_s",
    );
    let flat = ChamberGeometry {
        radius_m: R,
        height_m: f64::NAN,
    };
    check(
        series.write_frame(&frame(&good, 0.2, 2, 0.0, 0.0), &flat, None),
        "height_m",
    );
    let mut m = disc_map();
    m.values[1].1[3] = f64::NAN;
    check(
        series.write_frame(&frame(&good, 0.2, 2, 0.0, 0.0), &chamber, Some(&m)),
        "stress_peak_mean_mpa",
    );
    let mut m = disc_map();
    m.values[0].1.pop();
    check(
        series.write_frame(&frame(&good, 0.2, 2, 0.0, 0.0), &chamber, Some(&m)),
        "impacts_per_s",
    );
    let mut m = disc_map();
    m.bins[2].r_outer_m = f64::NAN;
    check(
        series.write_frame(&frame(&good, 0.2, 2, 0.0, 0.0), &chamber, Some(&m)),
        "bin 2 r_outer_m",
    );
    // Time must increase.
    check(
        series.write_frame(&frame(&good, 0.1, 2, 0.0, 0.0), &chamber, None),
        "not after",
    );
    // Nothing was written by the refused frames.
    assert_eq!(series.frames().len(), 1);
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), files_before);
    assert!(VtkSeries::new(tmp.path(), "a/b").is_err());
    assert!(VtkSeries::new(tmp.path(), "").is_err());
}

#[test]
fn resume_keeps_the_frames_before_the_restart() {
    let tmp = tempfile::tempdir().unwrap();
    let chamber = ChamberGeometry {
        radius_m: R,
        height_m: H,
    };
    let b = balls(2, 3);
    let mut s = VtkSeries::new(tmp.path(), "r").unwrap();
    for (k, t) in [0.1, 0.2, 0.3, 0.4].into_iter().enumerate() {
        s.write_frame(&frame(&b, t, k as u64, 0.0, 0.0), &chamber, None)
            .unwrap();
    }
    let mut r = VtkSeries::resume(tmp.path(), "r", 0.3).unwrap();
    assert_eq!(r.frames().len(), 2);
    let vtm = r
        .write_frame(&frame(&b, 0.3, 9, 0.0, 0.0), &chamber, None)
        .unwrap();
    assert_eq!(vtm, tmp.path().join("r_000002.vtm"));
    let sets = xml_datasets(&r.pvd_path(), "Collection");
    let ts: Vec<f64> = sets
        .iter()
        .map(|a| attr(a, "timestep").unwrap().parse().unwrap())
        .collect();
    assert_eq!(ts, [0.1, 0.2, 0.3]);
    assert!(VtkSeries::resume(tmp.path(), "none", 1.0)
        .unwrap()
        .frames()
        .is_empty());
}

/// The size estimate in the module doc ([`BYTES_PER_BALL`]) against real frames.
#[test]
fn frame_size_matches_the_estimate() {
    let tmp = tempfile::tempdir().unwrap();
    let chamber = ChamberGeometry {
        radius_m: R,
        height_m: H,
    };
    // A 5-ring polar map of 61 bins (1 + 6 + 12 + 18 + 24), two values.
    let mut bins = Vec::new();
    for ring in 0..5usize {
        let n = if ring == 0 { 1 } else { 6 * ring };
        for k in 0..n {
            bins.push(DiscBin {
                r_inner_m: R * ring as f64 / 5.0,
                r_outer_m: R * (ring + 1) as f64 / 5.0,
                theta_lo_rad: TAU * k as f64 / n as f64,
                theta_hi_rad: TAU * (k + 1) as f64 / n as f64,
            });
        }
    }
    let mut map = DiscCells::new(bins);
    let nb = map.bins.len();
    map.push_values("impacts_per_s", (0..nb).map(|i| 3.7 * i as f64).collect());
    map.push_values("energy_j_per_m2_per_s", vec![0.0123; nb]);
    let mut empty = 0.0;
    for n in [0usize, 125, 15_921] {
        let mut s = VtkSeries::new(tmp.path(), &format!("n{n}")).unwrap();
        let b = balls(n, 7);
        s.write_frame(&frame(&b, 0.5, 1, 1e-4, 0.1), &chamber, Some(&map))
            .unwrap();
        let size = |part: &str| {
            std::fs::metadata(tmp.path().join(format!("n{n}_{part}_000000.vtp")))
                .unwrap()
                .len() as f64
        };
        let vtm = std::fs::metadata(tmp.path().join(format!("n{n}_000000.vtm")))
            .unwrap()
            .len() as f64;
        let total = size("balls") + size("chamber") + size("substrate") + vtm;
        if n == 0 {
            empty = size("balls");
        }
        let per_ball = (size("balls") - empty) / n.max(1) as f64;
        eprintln!(
            "{n} balls: balls {:.0} B ({per_ball:.1} B/ball over an empty {empty:.0} B), \
             chamber {:.0} B, substrate {:.0} B ({nb} bins), vtm {vtm:.0} B, \
             frame {total:.0} B",
            size("balls"),
            size("chamber"),
            size("substrate")
        );
        assert!(
            n == 0 || (per_ball / BYTES_PER_BALL as f64 - 1.0).abs() < 0.05,
            "{per_ball} B/ball"
        );
        assert!(empty < 1500.0);
        assert!(size("chamber") < 10_000.0);
        assert!(size("substrate") < 50_000.0);
    }
}
