//! Broad phase: a uniform cell grid builds a Verlet list of candidate pairs within
//! r_i + r_j + skin; the list is reused until some ball has moved more than skin / 2
//! (Verlet 1967; Allen & Tildesley ch. 5); the displacement test runs in the drift loop
//! (`World::step`) against [`VerletList::ref_positions`]. O(N) per build, safe for any size mix
//! (cell edge = largest diameter + skin).

use super::state::Vec3;
use super::team::{Exec, Parts};

/// Verlet skin for a step of `dt_s` at a fastest ball speed `v_max_m_per_s` among balls of
/// smallest diameter `d_min_m`: skin = K sqrt(v dt d), clamped to [0.005, 0.25] d.
///
/// Why this form: per step the pair pass costs ~ (1 + a s/d) (the candidate shell grows
/// with the skin s) and list builds, one per s / (2 v dt) steps, cost ~ b 2 v dt / s;
/// the sum is least at s = sqrt(2 b v dt d / a). K = [`SKIN_K`] is b/a measured with
/// `bic bench --skin-d` (docs/performance.md, "Skin").
pub fn skin_for(dt_s: f64, v_max_m_per_s: f64, d_min_m: f64) -> f64 {
    let s = SKIN_K * (v_max_m_per_s * dt_s * d_min_m).sqrt();
    s.clamp(0.005 * d_min_m, 0.25 * d_min_m)
}

/// The constant of [`skin_for`] (dimensionless), from `bic bench --skin-d` at 10, 20 and
/// 50 steps per contact (docs/performance.md, "Skin").
pub const SKIN_K: f64 = 1.25;

/// Candidate pairs (i < j, sorted by (i, j)): both force paths add a ball's pair forces
/// in this order (deterministic whatever the thread count).
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    pub skin_m: f64,
    /// The ball law's contact range (m; 0: touching), listed beyond r_i + r_j too.
    pub range_m: f64,
    pub pair_i: Vec<u32>,
    pub pair_j: Vec<u32>,
    /// Positions at the last build, for the displacement criterion.
    ref_pos: Vec<Vec3>,
    // Reused scratch buffers (no allocation after warm-up).
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    scratch_j: Vec<u32>,
    /// Parallel build: per block of balls its pairs and candidate scratch.
    blocks: Vec<Block>,
    pub builds: u64,
}

/// Balls per task of the parallel list build.
const BUILD_BLOCK: usize = 1024;

/// One block's pairs (i, j) and candidate scratch, in the parallel build.
type Block = (Vec<u32>, Vec<u32>, Vec<u32>);

/// The cell grid of one build (counting-sorted ball indices per cell).
struct Grid<'a> {
    lo: Vec3,
    cell: f64,
    dims: [usize; 3],
    cell_start: &'a [u32],
    cell_items: &'a [u32],
}

impl Grid<'static> {
    /// The grid over the balls' bounding box, its cells not filled yet (`pos` not empty):
    /// cells of the largest diameter + skin, at most 128 a side.
    fn over(pos: &[Vec3], radius: &[f64], skin: f64) -> Self {
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let mut lo = pos[0];
        let mut hi = pos[0];
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let mut cell = 2.0 * rmax + skin;
        // Cap the grid at 128 cells a side (only matters for very sparse systems).
        let ext = hi - lo;
        cell = cell.max(ext.max() / 128.0).max(1e-12);
        let dims = [
            (ext.x / cell).floor() as usize + 1,
            (ext.y / cell).floor() as usize + 1,
            (ext.z / cell).floor() as usize + 1,
        ];
        Grid {
            lo,
            cell,
            dims,
            cell_start: &[],
            cell_items: &[],
        }
    }
}

impl Grid<'_> {
    fn cidx(&self, p: &Vec3) -> [usize; 3] {
        let d = &self.dims;
        [
            (((p.x - self.lo.x) / self.cell) as usize).min(d[0] - 1),
            (((p.y - self.lo.y) / self.cell) as usize).min(d[1] - 1),
            (((p.z - self.lo.z) / self.cell) as usize).min(d[2] - 1),
        ]
    }

    /// Appends the pairs (i, j), j > i, closer than r_i + r_j + skin, of the balls i in
    /// `range`, sorted by (i, j).
    #[allow(clippy::too_many_arguments)]
    fn pairs_of(
        &self,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        range: std::ops::Range<usize>,
        scratch: &mut Vec<u32>,
        pair_i: &mut Vec<u32>,
        pair_j: &mut Vec<u32>,
    ) {
        let dims = self.dims;
        let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        for i in range {
            let ci = self.cidx(&pos[i]);
            scratch.clear();
            for dz in -1i64..=1 {
                let z = ci[2] as i64 + dz;
                if z < 0 || z >= dims[2] as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let y = ci[1] as i64 + dy;
                    if y < 0 || y >= dims[1] as i64 {
                        continue;
                    }
                    for dx in -1i64..=1 {
                        let x = ci[0] as i64 + dx;
                        if x < 0 || x >= dims[0] as i64 {
                            continue;
                        }
                        let c = flat([x as usize, y as usize, z as usize]);
                        let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                        for &j in &self.cell_items[s..e] {
                            let ju = j as usize;
                            if ju <= i {
                                continue;
                            }
                            let cut = radius[i] + radius[ju] + skin;
                            if (pos[i] - pos[ju]).norm_squared() < cut * cut {
                                scratch.push(j);
                            }
                        }
                    }
                }
            }
            scratch.sort_unstable();
            for &j in scratch.iter() {
                pair_i.push(i as u32);
                pair_j.push(j);
            }
        }
    }

    /// [`Grid::pairs_of`] of all the balls, block b (`BUILD_BLOCK` balls) into `blocks[b]`,
    /// the blocks as tasks on `exec`.
    fn pairs_by_blocks(
        &self,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        blocks: &mut [Block],
        exec: Exec,
    ) {
        let (n, nblocks) = (pos.len(), blocks.len());
        let blocks = Parts::new(blocks, 1);
        exec.for_each_part(nblocks, &blocks, |b, block| {
            let (pi, pj, scratch) = &mut block[0];
            pi.clear();
            pj.clear();
            let range = b * BUILD_BLOCK..((b + 1) * BUILD_BLOCK).min(n);
            self.pairs_of(pos, radius, skin, range, scratch, pi, pj);
        });
    }
}

impl VerletList {
    pub fn new(skin_m: f64) -> Self {
        VerletList {
            skin_m,
            ..Default::default()
        }
    }

    /// Rebuild the pair list with a cell grid over the particles' bounding box.
    pub fn build(&mut self, pos: &[Vec3], radius: &[f64]) {
        self.build_with(pos, radius, Exec::Serial)
    }

    /// [`VerletList::build`], with the per-ball candidate search on `exec` (the same list
    /// on any executor).
    pub fn build_with(&mut self, pos: &[Vec3], radius: &[f64], exec: Exec) {
        let n = pos.len();
        self.builds += 1;
        self.pair_i.clear();
        self.pair_j.clear();
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(pos);
        if n == 0 {
            return;
        }
        // Pairs within r_i + r_j + range + skin: those the law may act on before the
        // next build.
        let skin = self.skin_m + self.range_m;
        let shape = Grid::over(pos, radius, skin);
        self.sort_into_cells(&shape, pos);
        let grid = Grid {
            cell_start: &self.cell_start,
            cell_items: &self.cell_items,
            ..shape
        };
        let nblocks = n.div_ceil(BUILD_BLOCK);
        if !exec.is_parallel() || nblocks < 2 {
            grid.pairs_of(
                pos,
                radius,
                skin,
                0..n,
                &mut self.scratch_j,
                &mut self.pair_i,
                &mut self.pair_j,
            );
            return;
        }
        // Candidates of each ball (j > i, sorted): independent per ball, so fixed blocks
        // of balls run in parallel into their own buffers, joined in block order (the
        // same list as one pass).
        if self.blocks.len() < nblocks {
            self.blocks.resize_with(nblocks, Default::default);
        }
        let blocks = &mut self.blocks[..nblocks];
        grid.pairs_by_blocks(pos, radius, skin, blocks, exec);
        for (pi, pj, _) in &self.blocks[..nblocks] {
            self.pair_i.extend_from_slice(pi);
            self.pair_j.extend_from_slice(pj);
        }
    }

    /// Counting sort of the balls into the cells of `grid`: `cell_items` holds the balls
    /// of cell c, increasing, from `cell_start[c]` to `cell_start[c + 1]`.
    fn sort_into_cells(&mut self, grid: &Grid, pos: &[Vec3]) {
        let dims = grid.dims;
        let ncell = dims[0] * dims[1] * dims[2];
        let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        self.cell_of.clear();
        for p in pos {
            let c = flat(grid.cidx(p)) as u32;
            self.cell_of.push(c);
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(pos.len(), 0);
        // Fill using a running cursor stored temporarily in scratch_j.
        self.scratch_j.clear();
        self.scratch_j.extend_from_slice(&self.cell_start[..ncell]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.scratch_j[c as usize];
            self.cell_items[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    /// Positions at the last build.
    pub fn ref_positions(&self) -> &[Vec3] {
        &self.ref_pos
    }

    pub fn len(&self) -> usize {
        self.pair_i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pair_i.is_empty()
    }
}

/// All overlapping pairs by brute force, O(N^2): the reference the tests compare against.
pub fn brute_force_contacts(pos: &[Vec3], radius: &[f64]) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let r = radius[i] + radius[j];
            if (pos[i] - pos[j]).norm_squared() < r * r {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
