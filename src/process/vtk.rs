//! ParaView output: a time series of VTK XML files showing the balls, the chamber and the
//! substrate map of a run, frame by frame.
//!
//! A pure writer: it knows nothing about the engine; the caller passes plain slices
//! ([`BallsFrame`], [`ChamberGeometry`], [`DiscCells`]). The engine's `Vec<Vector3<f64>>`
//! arrays can be passed without a copy as `bytemuck::cast_slice::<_, [f64; 3]>(&v)`.
//!
//! # Format
//! VTK XML (`version="1.0"`), **ASCII** data arrays: `Float64` with 9 significant digits
//! (`{:.8e}`, e.g. `-1.23456789e-3`; 1e-10 m at the chamber's scale), integers as
//! decimal `Int64`/`Int32`/`UInt64`. ASCII keeps the files diffable and the tests simple;
//! appended base64 would make the ball arrays only ~1.4x smaller at Float64 (~2.7x at
//! Float32). Non-finite input is refused (an [`std::io::ErrorKind::InvalidInput`] error
//! naming the field and index) before any file of the frame is written, so no file ever
//! holds `NaN` or `inf`.
//!
//! # Layout (all in the directory given to [`VtkSeries::new`], names deterministic)
//! ```text
//! STEM.pvd                      the collection: one <DataSet timestep=t file=STEM_NNNNNN.vtm/>
//!                               per frame, in time order; open this one in ParaView
//! STEM_NNNNNN.vtm               frame NNNNNN (0-based, zero-padded to 6 digits):
//!                               a vtkMultiBlockDataSet of three named blocks
//!   0 "balls"      STEM_balls_NNNNNN.vtp
//!   1 "chamber"    STEM_chamber_NNNNNN.vtp
//!   2 "substrate"  STEM_substrate_NNNNNN.vtp (an empty block, no file, for a frame
//!                               written without a map, so the block structure is stable)
//! ```
//! Why a multiblock per frame rather than one `.vtp` or three series: ParaView's XML
//! readers merge the pieces of one `.vtp` into a single polydata, which keeps only the
//! arrays every piece has (the balls' point arrays and the map's cell arrays would be
//! lost), while a `.vtm` keeps each part as its own block with its own arrays and name
//! (Extract Block, per-block colouring) under one pipeline object and one time axis.
//! ParaView's `.pvd` reader (vtkXMLCollectionReader) opens `.vtm` entries as multiblocks.
//! The numbered `.vtp` files also form plain file series that ParaView's file dialog
//! groups, e.g. `STEM_balls_..vtp` alone (time = frame index there).
//!
//! # Contents of a frame (LAB frame: z_lab = z_chamber_frame + `chamber_z_m`)
//! - **balls**: one point per ball (one `Verts` cell each) at its lab position, point data
//!   `radius` (m), `velocity` (m/s, lab: the given chamber-frame velocity plus
//!   (0, 0, `chamber_vz_m_per_s`)), `angular_velocity` (rad/s), `force` (N, as given),
//!   `id` (the ball's index in the slices). To see spheres: Glyph filter, Glyph Type
//!   Sphere, Scale Array `radius`, Scale Factor 2 (the sphere source has radius 0.5), or
//!   the Point Gaussian representation with Scale Array `radius`.
//! - **chamber**: the closed inner surface at its lab position, axis x = y = 0, bottom
//!   z = `chamber_z_m`, top z = `chamber_z_m` + height: [`CHAMBER_SEGMENTS`] side-wall
//!   quads plus a bottom and a top polygon, 2 x 64 shared points, outward normals; cell data
//!   `part` (0 side wall, 1 bottom, 2 top = substrate).
//! - **substrate**: the map on the top wall's lab plane, exactly one cell per bin, in bin
//!   order: a triangle strip (`Strips`) zig-zagging between the bin's outer and inner
//!   arcs (its own points; arcs in steps of at most 2 pi / [`ARC_SEGMENTS_PER_TURN`];
//!   r_inner = 0: the inner points are the centre). Not a polygon: VTK renders and
//!   integrates (Cell Size, Integrate Variables) a polygon as a fan from its first point,
//!   which is wrong for a concave annular sector (checked with VTK 9.7: +5 % area for a
//!   quarter ring, the hole filled for a half ring) and impossible for a full ring; a
//!   strip is exact for all of them. Cell data: `bin` (index), `area_m2` (the exact
//!   sector area) and every named value. Normals face -z, into the chamber. The map lies
//!   in the chamber's top disc: show the chamber as wireframe or with opacity, or
//!   threshold it to `part` < 2, to avoid z-fighting.
//! - each `.vtp` carries field data `TimeValue` (s), `step`, `chamber_z_m`.
//!
//! # Size (for the benchmark): ~[`BYTES_PER_BALL`] = 200 bytes per ball per frame
//! A ball costs 13 Float64 values (position, radius, velocity, angular velocity, force)
//! at 12-14 characters + a separator each (~186 B), plus its id, connectivity and offset
//! (digits + newline each): measured (tests, realistic magnitudes) 194 B/ball at 125
//! balls, 200 B/ball at 15,921 balls (longer ids). Fixed per frame: 1.4 KB for an empty
//! balls file, 8.1 KB for the chamber, 0.36 KB for the `.vtm`, and the map: ~42 KB for a
//! 5-ring polar map of 61 bins (814 strip points, 2 (arc segments + 1) per bin, at ~50 B
//! each, plus ~15 B per bin per value), and ~0.1 KB per frame in the `.pvd`. So a frame of
//! 125 balls is 25.7 KB of balls file, 34 KB without a map, 76 KB with the 61-bin map;
//! 15,921 balls: 3.19 MB of balls file, 3.20 MB without a map, 3.24 MB with it.
//! Each file is written with [`crate::io::atomic_write`] (fsync + rename).

use crate::io::atomic_write;
use std::f64::consts::TAU;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

/// Segments of the chamber's side wall (and points of each of its two rim circles).
pub const CHAMBER_SEGMENTS: usize = 64;

/// Arc resolution of the substrate strips: an arc of span s gets
/// ceil(s / (2 pi / ARC_SEGMENTS_PER_TURN)) segments, at least one.
pub const ARC_SEGMENTS_PER_TURN: usize = 64;

/// Estimated bytes per ball per frame of the balls file (ASCII format above), for sizing
/// output: 194 measured at 125 balls, 200 at 15,921 (the ids get longer); the tests
/// check it to 5 %.
pub const BYTES_PER_BALL: usize = 200;

/// One frame of the balls, chamber-frame positions and velocities (the writer moves them
/// into the lab frame). All slices must have the same length.
#[derive(Clone, Copy, Debug)]
pub struct BallsFrame<'a> {
    /// Simulated time (s); strictly increasing from frame to frame.
    pub time_s: f64,
    /// The step number (written as field data only).
    pub step: u64,
    /// Lab displacement of the chamber, A sin(2 pi f t) (m).
    pub chamber_z_m: f64,
    /// Lab velocity of the chamber (m/s), added to `vel_m_per_s`'s z; pass 0 when the
    /// velocities given are already lab-frame.
    pub chamber_vz_m_per_s: f64,
    /// Ball centres in the chamber frame (m): axis x = y = 0, bottom z = 0.
    pub pos_m: &'a [[f64; 3]],
    /// Ball radii (m).
    pub radius_m: &'a [f64],
    /// Ball velocities in the chamber frame (m/s).
    pub vel_m_per_s: &'a [[f64; 3]],
    /// Angular velocities (rad/s).
    pub omega_rad_per_s: &'a [[f64; 3]],
    /// Force on each ball (N), written as given.
    pub force_n: &'a [[f64; 3]],
}

/// The chamber's inner cylinder: radius and height (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChamberGeometry {
    pub radius_m: f64,
    pub height_m: f64,
}

/// One bin of the substrate map: an annular sector of the top wall, in the chamber's
/// polar coordinates (theta from +x towards +y). 0 <= r_inner < r_outer,
/// theta_lo < theta_hi <= theta_lo + 2 pi (r_inner = 0: a pie slice or the whole disc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiscBin {
    pub r_inner_m: f64,
    pub r_outer_m: f64,
    pub theta_lo_rad: f64,
    pub theta_hi_rad: f64,
}

impl DiscBin {
    /// Exact area of the sector (m^2).
    pub fn area_m2(&self) -> f64 {
        let span = (self.theta_hi_rad - self.theta_lo_rad).min(TAU);
        0.5 * span * (self.r_outer_m * self.r_outer_m - self.r_inner_m * self.r_inner_m)
    }
}

/// The substrate map: bins and named per-bin values (e.g. `impacts_per_s`,
/// `stress_peak_mean_mpa`, `energy_j_per_m2_per_s`), each with one value per bin.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiscCells {
    pub bins: Vec<DiscBin>,
    pub values: Vec<(String, Vec<f64>)>,
}

impl DiscCells {
    pub fn new(bins: Vec<DiscBin>) -> DiscCells {
        DiscCells {
            bins,
            values: Vec::new(),
        }
    }

    /// Adds a named cell array (checked when a frame is written).
    pub fn push_values(&mut self, name: &str, values: Vec<f64>) {
        self.values.push((name.to_string(), values));
    }
}

/// A time series being written: its directory, stem and the frames written so far.
#[derive(Clone, Debug)]
pub struct VtkSeries {
    dir: PathBuf,
    stem: String,
    /// (time_s, `.vtm` file name) of every frame, in order; index = frame number.
    frames: Vec<(f64, String)>,
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, format!("vtk output: {msg}"))
}

fn finite(name: &str, x: f64) -> io::Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(format!("{name} is not finite ({x})")))
    }
}

impl VtkSeries {
    /// A new, empty series `dir/STEM.pvd` (the directory is created). The stem may hold
    /// ASCII letters, digits, `_`, `-` and `.`. Files of an older series with the same
    /// stem are overwritten frame by frame; any beyond the new series' end stay on disk
    /// but are not listed in the `.pvd`.
    pub fn new(dir: &Path, stem: &str) -> io::Result<VtkSeries> {
        let ok = !stem.is_empty()
            && stem
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
        if !ok {
            return Err(invalid(format!(
                "stem {stem:?} must be non-empty ASCII letters, digits, '_', '-', '.'"
            )));
        }
        std::fs::create_dir_all(dir)?;
        Ok(VtkSeries {
            dir: dir.to_path_buf(),
            stem: stem.to_string(),
            frames: Vec::new(),
        })
    }

    /// Continues a series after `bic simulate --resume`: reads `dir/STEM.pvd` if there
    /// is one and keeps its frames with time < `before_time_s` (pass the time from which
    /// the resumed run writes frames again); the next frame takes the next number. No
    /// `.pvd` yet: an empty series, as [`VtkSeries::new`].
    pub fn resume(dir: &Path, stem: &str, before_time_s: f64) -> io::Result<VtkSeries> {
        let mut s = VtkSeries::new(dir, stem)?;
        let text = match std::fs::read_to_string(s.pvd_path()) {
            Ok(t) => t,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(s),
            Err(e) => return Err(e),
        };
        let pvd = s.pvd_path();
        let bad = |why: &str| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: {why}", pvd.display()),
            )
        };
        for tag in text.split("<DataSet ").skip(1) {
            let tag = tag.split("/>").next().unwrap_or("");
            let attr = |key: &str| -> Option<&str> {
                let start = tag.find(&format!("{key}=\""))? + key.len() + 2;
                let len = tag[start..].find('"')?;
                Some(&tag[start..start + len])
            };
            let t: f64 = attr("timestep")
                .and_then(|v| v.parse().ok())
                .filter(|t: &f64| t.is_finite())
                .ok_or_else(|| bad("a DataSet without a finite timestep"))?;
            let file = attr("file").ok_or_else(|| bad("a DataSet without a file"))?;
            if file != s.vtm_name(s.frames.len()) {
                return Err(bad(&format!(
                    "entry {} is {file:?}, not {:?}",
                    s.frames.len(),
                    s.vtm_name(s.frames.len())
                )));
            }
            if s.frames.last().is_some_and(|&(last, _)| t <= last) {
                return Err(bad("timesteps are not increasing"));
            }
            if t >= before_time_s {
                break;
            }
            s.frames.push((t, file.to_string()));
        }
        Ok(s)
    }

    /// (time_s, `.vtm` file name) of each frame so far.
    pub fn frames(&self) -> &[(f64, String)] {
        &self.frames
    }

    /// The collection file, `dir/STEM.pvd`.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.stem))
    }

    fn vtm_name(&self, frame: usize) -> String {
        format!("{}_{frame:06}.vtm", self.stem)
    }

    fn part_name(&self, part: &str, frame: usize) -> String {
        format!("{}_{part}_{frame:06}.vtp", self.stem)
    }

    /// Writes one frame (three `.vtp` files and the `.vtm`, each atomically, all built and
    /// checked in memory first), then refreshes the `.pvd`, so that a run stopped at any
    /// point leaves a valid collection. Returns the `.vtm`'s path. Refuses (InvalidInput,
    /// nothing written) non-finite values, slices of unequal length, a bad chamber or map,
    /// and a time not after the previous frame's.
    pub fn write_frame(
        &mut self,
        balls: &BallsFrame,
        chamber: &ChamberGeometry,
        disc: Option<&DiscCells>,
    ) -> io::Result<PathBuf> {
        let t = finite("time_s", balls.time_s)?;
        if let Some(&(last, _)) = self.frames.last() {
            if t <= last {
                return Err(invalid(format!(
                    "time_s {t} is not after the previous frame's {last}"
                )));
            }
        }
        let r = finite("chamber.radius_m", chamber.radius_m)?;
        let h = finite("chamber.height_m", chamber.height_m)?;
        if r <= 0.0 || h <= 0.0 {
            return Err(invalid(format!(
                "chamber radius {r} m and height {h} m must be positive"
            )));
        }
        let cz = finite("chamber_z_m", balls.chamber_z_m)?;
        finite("chamber_vz_m_per_s", balls.chamber_vz_m_per_s)?;
        finite("chamber_z_m + height_m", cz + h)?;
        let field = field_data(t, balls.step, cz);

        let frame = self.frames.len();
        let balls_xml = balls_vtp(balls, &field)?;
        let chamber_xml = chamber_vtp(chamber, cz, &field)?;
        let disc_xml = disc.map(|d| disc_vtp(d, cz + h, &field)).transpose()?;

        let balls_name = self.part_name("balls", frame);
        let chamber_name = self.part_name("chamber", frame);
        let disc_name = self.part_name("substrate", frame);
        let mut vtm = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\" byte_order=\"LittleEndian\">\n\
             <vtkMultiBlockDataSet>\n",
        );
        let _ = writeln!(
            vtm,
            "<DataSet index=\"0\" name=\"balls\" file=\"{balls_name}\"/>"
        );
        let _ = writeln!(
            vtm,
            "<DataSet index=\"1\" name=\"chamber\" file=\"{chamber_name}\"/>"
        );
        if disc_xml.is_some() {
            let _ = writeln!(
                vtm,
                "<DataSet index=\"2\" name=\"substrate\" file=\"{disc_name}\"/>"
            );
        } else {
            vtm.push_str("<DataSet index=\"2\" name=\"substrate\"/>\n");
        }
        vtm.push_str("</vtkMultiBlockDataSet>\n</VTKFile>\n");

        atomic_write(&self.dir.join(&balls_name), balls_xml.as_bytes())?;
        atomic_write(&self.dir.join(&chamber_name), chamber_xml.as_bytes())?;
        if let Some(x) = &disc_xml {
            atomic_write(&self.dir.join(&disc_name), x.as_bytes())?;
        }
        let vtm_name = self.vtm_name(frame);
        let vtm_path = self.dir.join(&vtm_name);
        atomic_write(&vtm_path, vtm.as_bytes())?;
        self.frames.push((t, vtm_name));
        self.finish()?;
        Ok(vtm_path)
    }

    /// Writes (or refreshes) `dir/STEM.pvd` listing every frame so far; returns its path.
    /// [`VtkSeries::write_frame`] already calls it; calling it again is harmless.
    pub fn finish(&self) -> io::Result<PathBuf> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
             <Collection>\n",
        );
        for (t, file) in &self.frames {
            // `{}` of an f64 is its shortest exact decimal: it parses back to the same time.
            let _ = writeln!(
                s,
                "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>"
            );
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        let path = self.pvd_path();
        atomic_write(&path, s.as_bytes())?;
        Ok(path)
    }
}

/// XML attribute/text escaping for user-given array names.
fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            _ => o.push(c),
        }
    }
    o
}

const VTP_HEAD: &str = "<?xml version=\"1.0\"?>\n\
    <VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n\
    <PolyData>\n";
const VTP_TAIL: &str = "</Piece>\n</PolyData>\n</VTKFile>\n";

fn field_data(t: f64, step: u64, cz: f64) -> String {
    // `{:e}` of an f64 is the shortest exact form.
    format!(
        "<FieldData>\n\
         <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{t:e}</DataArray>\n\
         <DataArray type=\"UInt64\" Name=\"step\" NumberOfTuples=\"1\" format=\"ascii\">{step}</DataArray>\n\
         <DataArray type=\"Float64\" Name=\"chamber_z_m\" NumberOfTuples=\"1\" format=\"ascii\">{cz:e}</DataArray>\n\
         </FieldData>\n"
    )
}

fn open_array(out: &mut String, ty: &str, name: &str, comps: usize) {
    let _ = writeln!(
        out,
        "<DataArray type=\"{ty}\" Name=\"{}\" NumberOfComponents=\"{comps}\" format=\"ascii\">",
        escape(name)
    );
}

const CLOSE_ARRAY: &str = "</DataArray>\n";

/// One ASCII Float64 value, 9 significant digits.
fn push_f64(out: &mut String, x: f64) {
    let _ = write!(out, "{x:.8e}");
}

/// A Float64 array of `comps` components, one tuple per line; every value is checked.
fn f64_array<I>(
    out: &mut String,
    name: &str,
    label: &str,
    comps: usize,
    values: I,
) -> io::Result<()>
where
    I: IntoIterator<Item = f64>,
{
    open_array(out, "Float64", name, comps);
    for (k, x) in values.into_iter().enumerate() {
        if !x.is_finite() {
            let at = if comps == 1 {
                format!("{label}[{k}]")
            } else {
                format!("{label}[{}][{}]", k / comps, k % comps)
            };
            return Err(invalid(format!("{at} is not finite ({x})")));
        }
        push_f64(out, x);
        out.push(if k % comps == comps - 1 { '\n' } else { ' ' });
    }
    out.push_str(CLOSE_ARRAY);
    Ok(())
}

/// An integer array, one value per line.
fn int_array<I>(out: &mut String, ty: &str, name: &str, values: I)
where
    I: IntoIterator<Item = u64>,
{
    open_array(out, ty, name, 1);
    for v in values {
        let _ = writeln!(out, "{v}");
    }
    out.push_str(CLOSE_ARRAY);
}

/// `Verts`/`Strips` topology from the cells' point counts (consecutive points).
fn topology(out: &mut String, tag: &str, counts: &[usize]) {
    let _ = writeln!(out, "<{tag}>");
    let total: usize = counts.iter().sum();
    int_array(out, "Int64", "connectivity", 0..total as u64);
    let ends = counts.iter().scan(0u64, |acc, &c| {
        *acc += c as u64;
        Some(*acc)
    });
    int_array(out, "Int64", "offsets", ends);
    let _ = writeln!(out, "</{tag}>");
}

fn piece_open(out: &mut String, points: usize, verts: usize, polys: usize) {
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{points}\" NumberOfVerts=\"{verts}\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{polys}\">"
    );
}

fn flat3(v: &[[f64; 3]]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flat_map(|a| a.iter().copied())
}

fn balls_vtp(b: &BallsFrame, field: &str) -> io::Result<String> {
    let n = b.pos_m.len();
    for (name, len) in [
        ("radius_m", b.radius_m.len()),
        ("vel_m_per_s", b.vel_m_per_s.len()),
        ("omega_rad_per_s", b.omega_rad_per_s.len()),
        ("force_n", b.force_n.len()),
    ] {
        if len != n {
            return Err(invalid(format!("{name} has {len} entries, pos_m {n}")));
        }
    }
    // Check the chamber-frame inputs themselves first, so that the error names them.
    for (name, v) in [
        ("pos_m", b.pos_m),
        ("vel_m_per_s", b.vel_m_per_s),
        ("omega_rad_per_s", b.omega_rad_per_s),
        ("force_n", b.force_n),
    ] {
        if let Some(k) = flat3(v).position(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "{name}[{}][{}] is not finite ({})",
                k / 3,
                k % 3,
                v[k / 3][k % 3]
            )));
        }
    }
    let mut o = String::with_capacity(1024 + n * (BYTES_PER_BALL + 16));
    o.push_str(VTP_HEAD);
    o.push_str(field);
    piece_open(&mut o, n, n, 0);
    o.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    f64_array(&mut o, "radius", "radius_m", 1, b.radius_m.iter().copied())?;
    let vz = b.chamber_vz_m_per_s;
    let vel = b.vel_m_per_s.iter().flat_map(|v| [v[0], v[1], v[2] + vz]);
    f64_array(&mut o, "velocity", "vel_m_per_s + chamber_vz", 3, vel)?;
    let omega = flat3(b.omega_rad_per_s);
    f64_array(&mut o, "angular_velocity", "omega_rad_per_s", 3, omega)?;
    f64_array(&mut o, "force", "force_n", 3, flat3(b.force_n))?;
    int_array(&mut o, "Int64", "id", 0..n as u64);
    o.push_str("</PointData>\n<CellData>\n</CellData>\n<Points>\n");
    let cz = b.chamber_z_m;
    let pos = b.pos_m.iter().flat_map(|p| [p[0], p[1], p[2] + cz]);
    f64_array(&mut o, "Points", "pos_m + chamber_z", 3, pos)?;
    o.push_str("</Points>\n");
    topology(&mut o, "Verts", &vec![1; n]);
    o.push_str(VTP_TAIL);
    Ok(o)
}

fn chamber_vtp(c: &ChamberGeometry, cz: f64, field: &str) -> io::Result<String> {
    let m = CHAMBER_SEGMENTS;
    let ring = |z: f64| {
        (0..m).flat_map(move |k| {
            let a = TAU * k as f64 / m as f64;
            [c.radius_m * a.cos(), c.radius_m * a.sin(), z]
        })
    };
    let mut o = String::with_capacity(16 * 1024);
    o.push_str(VTP_HEAD);
    o.push_str(field);
    piece_open(&mut o, 2 * m, 0, m + 2);
    o.push_str("<PointData>\n</PointData>\n<CellData Scalars=\"part\">\n");
    let parts = (0..m).map(|_| 0).chain([1, 2]);
    int_array(&mut o, "Int32", "part", parts);
    o.push_str("</CellData>\n<Points>\n");
    // Points 0..m: bottom rim, m..2m: top rim.
    let pts = ring(cz).chain(ring(cz + c.height_m));
    f64_array(&mut o, "Points", "chamber points", 3, pts)?;
    o.push_str("</Points>\n<Polys>\n");
    let mut conn: Vec<u64> = Vec::with_capacity(6 * m);
    let mut ends: Vec<u64> = Vec::with_capacity(m + 2);
    let m64 = m as u64;
    for k in 0..m64 {
        let k1 = (k + 1) % m64;
        // Counter-clockwise seen from outside: outward normal.
        conn.extend([k, k1, m64 + k1, m64 + k]);
        ends.push(conn.len() as u64);
    }
    conn.extend((0..m64).rev()); // bottom, seen from below: normal -z
    ends.push(conn.len() as u64);
    conn.extend(m64..2 * m64); // top: normal +z
    ends.push(conn.len() as u64);
    int_array(&mut o, "Int64", "connectivity", conn);
    int_array(&mut o, "Int64", "offsets", ends);
    o.push_str("</Polys>\n");
    o.push_str(VTP_TAIL);
    Ok(o)
}

/// The (x, y) points of one bin's triangle strip: outer and inner arc points in turn,
/// o0 i0 o1 i1 ... (r_inner = 0: the inner points are the centre, every second triangle
/// is degenerate). The first triangle (o0, i0, o1) faces -z, into the chamber.
fn bin_strip(b: &DiscBin) -> Vec<[f64; 2]> {
    let step = TAU / ARC_SEGMENTS_PER_TURN as f64;
    let span = (b.theta_hi_rad - b.theta_lo_rad).min(TAU);
    let segs = ((span / step) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
    let mut p = Vec::with_capacity(2 * (segs + 1));
    for k in 0..=segs {
        let a = b.theta_lo_rad + span * k as f64 / segs as f64;
        let (sin, cos) = a.sin_cos();
        p.push([b.r_outer_m * cos, b.r_outer_m * sin]);
        p.push([b.r_inner_m * cos, b.r_inner_m * sin]);
    }
    p
}

fn disc_vtp(d: &DiscCells, z: f64, field: &str) -> io::Result<String> {
    for (i, b) in d.bins.iter().enumerate() {
        finite(&format!("disc bin {i} r_inner_m"), b.r_inner_m)?;
        finite(&format!("disc bin {i} r_outer_m"), b.r_outer_m)?;
        finite(&format!("disc bin {i} theta_lo_rad"), b.theta_lo_rad)?;
        finite(&format!("disc bin {i} theta_hi_rad"), b.theta_hi_rad)?;
        let span = b.theta_hi_rad - b.theta_lo_rad;
        if !(b.r_inner_m >= 0.0 && b.r_outer_m > b.r_inner_m) {
            return Err(invalid(format!(
                "disc bin {i}: radii {} .. {} m (need 0 <= r_inner < r_outer)",
                b.r_inner_m, b.r_outer_m
            )));
        }
        if !(span > 0.0 && span <= TAU * (1.0 + 1e-12)) {
            return Err(invalid(format!(
                "disc bin {i}: theta {} .. {} rad (need a span in (0, 2 pi])",
                b.theta_lo_rad, b.theta_hi_rad
            )));
        }
    }
    let nb = d.bins.len();
    for (k, (name, v)) in d.values.iter().enumerate() {
        if name.is_empty() || name == "bin" || name == "area_m2" {
            return Err(invalid(format!(
                "disc value name {name:?} is empty or reserved"
            )));
        }
        if d.values[..k].iter().any(|(other, _)| other == name) {
            return Err(invalid(format!("disc value {name:?} given twice")));
        }
        if v.len() != nb {
            return Err(invalid(format!(
                "disc value {name:?} has {} entries for {nb} bins",
                v.len()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(invalid(format!(
                "disc value {name:?}[{i}] is not finite ({})",
                v[i]
            )));
        }
    }
    // One strip cell per bin, in bin order, each with its own points.
    let strips: Vec<Vec<[f64; 2]>> = d.bins.iter().map(bin_strip).collect();
    let counts: Vec<usize> = strips.iter().map(Vec::len).collect();
    let npts: usize = counts.iter().sum();
    let mut o = String::with_capacity(2048 + npts * 48 + nb * 16 * (2 + d.values.len()));
    o.push_str(VTP_HEAD);
    o.push_str(field);
    let _ = writeln!(
        o,
        "<Piece NumberOfPoints=\"{npts}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"{nb}\" NumberOfPolys=\"0\">"
    );
    let scalars = d.values.first().map_or("bin", |(n, _)| n.as_str());
    let _ = writeln!(
        o,
        "<PointData>\n</PointData>\n<CellData Scalars=\"{}\">",
        escape(scalars)
    );
    int_array(&mut o, "Int32", "bin", 0..nb as u64);
    let area = d.bins.iter().map(DiscBin::area_m2);
    f64_array(&mut o, "area_m2", "disc area", 1, area)?;
    for (name, v) in &d.values {
        f64_array(&mut o, name, name, 1, v.iter().copied())?;
    }
    o.push_str("</CellData>\n<Points>\n");
    let pts = strips.iter().flatten().flat_map(|p| [p[0], p[1], z]);
    f64_array(&mut o, "Points", "disc points", 3, pts)?;
    o.push_str("</Points>\n");
    topology(&mut o, "Strips", &counts);
    o.push_str(VTP_TAIL);
    Ok(o)
}

#[cfg(test)]
mod tests;
