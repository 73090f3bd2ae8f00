//! Sparse fluid index and face numbering.
//!
//! Only fluid cells are stored, in Morton (Z-order) so that every 2^l x 2^l x 2^l block of the
//! image is a contiguous range of cells: that gives the multigrid its coarse cells for free and
//! keeps neighbours close in memory. With a pressure drop, one *ghost* cell per fluid cell of the
//! last slice is appended beyond the outlet: it carries no pressure unknown, only the outlet face.
//!
//! Face numbering: the velocity unknown of component `c` stored at cell `P` is the one on the
//! *low* `c`-face of `P` (between `P - e_c` and `P`). The inlet face of a first-slice cell and the
//! outlet face (low face of the ghost) are half control volumes (see `mod.rs`).
//!
//! Per cell, one u32 `mask` holds: bit `ACTIVE+c` = the `c`-face is an unknown; bit `HALF+c` =
//! it is a half control volume; bit `GHOST` = outlet ghost (or dummy) cell; 5 bits at `8+5c` =
//! twice the diagonal of the viscous operator of that face (every entry is a multiple of 1/2).
//! Directions are numbered 0:-x 1:+x 2:-y 3:+y 4:-z 5:+z. A face's neighbour face in direction
//! `d` is the same-component face of `nbr[d]`; it couples iff that face is an unknown.

use super::error::StokesError;
use super::section::{Section, MAX_SPAN};
use super::surface::SurfaceLinks;
use super::wall_closure::{plane_wall_coefficient, DuctFactors, Run, MAX_RUN};
use super::{Drive, Sides, StokesParams, WallClosure};
use crate::geom::{linear, Dims};
use crate::image::voxel::PoreMask;

pub(crate) const NONE: u32 = u32::MAX;
pub(crate) const ACTIVE: u32 = 0;
pub(crate) const HALF: u32 = 3;
pub(crate) const GHOST: u32 = 1 << 6;
const DIAG_SHIFT: usize = 8;
#[inline(always)]
pub(crate) fn active_bit(c: usize) -> u32 {
    1 << (ACTIVE as usize + c)
}
#[inline(always)]
pub(crate) fn half_bit(c: usize) -> u32 {
    1 << (HALF as usize + c)
}

/// Interleave the low 21 bits of i, j, k (x lowest) into a Morton key.
pub(crate) fn morton(i: usize, j: usize, k: usize) -> u64 {
    fn spread(v: usize) -> u64 {
        let mut x = (v as u64) & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f00000000ffff;
        x = (x | (x << 16)) & 0x1f0000ff0000ff;
        x = (x | (x << 8)) & 0x100f00f00f00f00f;
        x = (x | (x << 4)) & 0x10c30c30c30c30c3;
        x = (x | (x << 2)) & 0x1249249249249249;
        x
    }
    spread(i) | (spread(j) << 1) | (spread(k) << 2)
}

/// The sparse fluid grid of one solve.
pub(crate) struct Grid {
    /// Image dims (including buffer slices).
    pub dims: Dims,
    pub axis: usize,
    /// Periodic wrap per direction.
    #[allow(dead_code)]
    pub periodic: [bool; 3],
    /// Pressure drop (inlet/outlet faces, ghosts) rather than periodic body force.
    pub pressure_drive: bool,
    /// Cells including ghosts and the dummy (the last, index `n - 1`).
    pub n: usize,
    /// Fluid (non-ghost) cells.
    pub n_fluid: usize,
    /// Image linear index of each cell (for a ghost: of the last-slice cell it continues).
    pub lin: Vec<u32>,
    pub nbr: Vec<[u32; 6]>,
    pub mask: Vec<u32>,
    /// Pore voxels of the input that were dropped (not on a percolating path).
    pub dropped: usize,
    /// Periodic direction of length 1: the face wraps onto its own cell (no gradient, no flux).
    pub self_wrap: [bool; 3],
    /// Viscous diagonal added by the wall closure to each face (0 with `WallClosure::Linear`).
    pub wall_extra: Vec<[f32; 3]>,
}

impl Grid {
    #[inline(always)]
    pub fn dummy(&self) -> usize {
        self.n - 1
    }

    /// Ghost (outlet) cell or the dummy: no pressure unknown.
    #[inline(always)]
    pub fn is_ghost(&self, i: usize) -> bool {
        self.mask[i] & GHOST != 0
    }

    /// Weight of the axis face of cell `i` in the flow-rate average (0 if not an unknown).
    #[inline(always)]
    pub fn axis_weight(&self, i: usize) -> f64 {
        let m = self.mask[i];
        let a = self.axis;
        if m & active_bit(a) == 0 {
            0.0
        } else if m & half_bit(a) != 0 {
            0.5
        } else {
            1.0
        }
    }

    /// Approximate bytes held by the grid.
    pub fn bytes(&self) -> usize {
        self.n * (4 + 24 + 4 + 12)
    }

    /// Viscous diagonal of face `c` of cell `i` (0 if not an unknown).
    #[inline(always)]
    pub fn diag(&self, i: usize, c: usize) -> f64 {
        0.5 * self.d2(i, c) as f64 + unsafe { self.wall_extra.get_unchecked(i)[c] } as f64
    }

    /// The same in f32 (multigrid).
    #[inline(always)]
    pub fn diag32(&self, i: usize, c: usize) -> f32 {
        0.5 * self.d2(i, c) as f32 + unsafe { self.wall_extra.get_unchecked(i)[c] }
    }

    /// Twice the viscous diagonal of face `c` of cell `i` (0 if not an unknown).
    #[inline(always)]
    pub fn d2(&self, i: usize, c: usize) -> u32 {
        (self.mask[i] >> (DIAG_SHIFT + 5 * c)) & 31
    }

    /// Coordinates of cell `i` in the extended grid (a ghost sits at `dims[axis]`).
    #[inline]
    pub fn coord(&self, i: usize) -> [usize; 3] {
        let mut c = crate::geom::unlinear(self.dims, self.lin[i] as usize);
        if self.is_ghost(i) {
            c[self.axis] += 1;
        }
        c
    }

    pub fn build(mask: &PoreMask, params: &StokesParams) -> Result<Grid, StokesError> {
        let dims = mask.dims;
        let axis = params.axis.index();
        let pressure_drive = matches!(params.drive, Drive::PressureDrop { .. });
        let mut periodic = [false; 3];
        for (t, p) in periodic.iter_mut().enumerate() {
            *p = if t == axis {
                !pressure_drive
            } else {
                matches!(params.sides, Sides::Periodic)
            };
        }
        let keep = percolating(mask, axis, periodic, pressure_drive)?;
        let n_pore = mask.pore.iter().filter(|&&p| p).count();
        let n_keep = keep.iter().filter(|&&p| p).count();
        let na = dims[axis];
        let mut ext = dims;
        if pressure_drive {
            ext[axis] += 1;
        }
        if ext.iter().any(|&d| d > u16::MAX as usize) {
            return Err(StokesError::InvalidInput(
                "image too large (> 65535 voxels per side)".into(),
            ));
        }
        // cells: kept fluid + ghosts beyond the outlet
        let mut cells: Vec<(u64, [u16; 3], u32)> = Vec::with_capacity(n_keep + n_keep / 8);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let l = linear(dims, i, j, k);
                    if keep[l] {
                        cells.push((morton(i, j, k), [i as u16, j as u16, k as u16], l as u32));
                        let c = [i, j, k];
                        if pressure_drive && c[axis] == na - 1 {
                            let mut g = c;
                            g[axis] = na;
                            cells.push((
                                morton(g[0], g[1], g[2]),
                                [g[0] as u16, g[1] as u16, g[2] as u16],
                                l as u32,
                            ));
                        }
                    }
                }
            }
        }
        drop(keep);
        cells.sort_unstable_by_key(|c| c.0);
        let n = cells.len();
        if n >= NONE as usize {
            return Err(StokesError::InvalidInput(
                "too many fluid voxels for a u32 index".into(),
            ));
        }
        let mut dense = vec![NONE; ext[0] * ext[1] * ext[2]];
        let mut coord = Vec::with_capacity(n);
        let mut lin = Vec::with_capacity(n);
        for (idx, c) in cells.iter().enumerate() {
            let cc = [c.1[0] as usize, c.1[1] as usize, c.1[2] as usize];
            dense[linear(ext, cc[0], cc[1], cc[2])] = idx as u32;
            coord.push(c.1);
            lin.push(c.2);
        }
        drop(cells);
        let coord = coord;
        let ghost_of = |cc: [usize; 3]| pressure_drive && cc[axis] == na;
        // neighbour in direction d of coordinate cc, with wrap; None outside the domain
        let step = |cc: [usize; 3], d: usize| -> Option<[usize; 3]> {
            let t = d / 2;
            let mut o = cc;
            if d % 2 == 1 {
                if cc[t] + 1 < ext[t] {
                    o[t] += 1;
                } else if periodic[t] {
                    o[t] = 0;
                } else {
                    return None;
                }
            } else if cc[t] > 0 {
                o[t] -= 1;
            } else if periodic[t] {
                o[t] = ext[t] - 1;
            } else {
                return None;
            }
            Some(o)
        };
        let at = |o: [usize; 3]| dense[linear(ext, o[0], o[1], o[2])];
        let mut nbr = vec![[NONE; 6]; n];
        for idx in 0..n {
            let cc = [
                coord[idx][0] as usize,
                coord[idx][1] as usize,
                coord[idx][2] as usize,
            ];
            let g = ghost_of(cc);
            for d in 0..6 {
                if g && d == 2 * axis + 1 {
                    continue;
                }
                if let Some(o) = step(cc, d) {
                    let q = at(o);
                    if q != NONE && q as usize != idx {
                        // a fluid cell never sees a ghost except across +axis
                        if !g && ghost_of(o) && d != 2 * axis + 1 {
                            continue;
                        }
                        nbr[idx][d] = q;
                    }
                }
            }
        }
        // face activity
        let mut m = vec![0u32; n];
        for idx in 0..n {
            let cc = [
                coord[idx][0] as usize,
                coord[idx][1] as usize,
                coord[idx][2] as usize,
            ];
            if ghost_of(cc) {
                m[idx] |= GHOST | active_bit(axis) | half_bit(axis);
                continue;
            }
            for c in 0..3 {
                let self_wrap = periodic[c] && ext[c] == 1;
                if nbr[idx][2 * c] != NONE || self_wrap {
                    m[idx] |= active_bit(c);
                } else if c == axis && pressure_drive && cc[axis] == 0 {
                    m[idx] |= active_bit(c) | half_bit(c);
                }
            }
        }
        let fluid_at = |o: [usize; 3]| -> bool {
            let q = at(o);
            q != NONE && !ghost_of(o)
        };
        // stencil: neighbour bits and diagonal
        let mut walls2 = vec![[[0u8; 4]; 3]; n];
        for idx in 0..n {
            let cc = [
                coord[idx][0] as usize,
                coord[idx][1] as usize,
                coord[idx][2] as usize,
            ];
            for c in 0..3 {
                if m[idx] & active_bit(c) == 0 {
                    continue;
                }
                let half = m[idx] & half_bit(c) != 0;
                let mut dg2: u32 = 0; // twice the diagonal
                let mut wl2: u32 = 0; // twice the part of it from no-slip walls across the face
                let mut wall_dirs: u8 = 0; // directions in which those walls are
                let mut wf2: u32 = 0; // of which walls that are a fluid|solid face a voxel away
                let mut wf_dirs: u8 = 0; // directions of those
                for d in 0..6 {
                    let t = d / 2;
                    let w2: u32 = if half && t != c { 1 } else { 2 }; // twice the weight
                    let q = nbr[idx][d];
                    if q != NONE && m[q as usize] & active_bit(c) != 0 {
                        dg2 += w2;
                        continue;
                    }
                    let o = step(cc, d);
                    if o.map(|o| o == cc).unwrap_or(false) {
                        continue; // periodic wrap onto itself: no contribution
                    }
                    if t == c {
                        // normal direction
                        let outward =
                            half && ((d % 2 == 0 && !ghost_of(cc)) || (d % 2 == 1 && ghost_of(cc)));
                        if !outward {
                            dg2 += w2; // u = 0 on the solid (or boundary) face a distance h away
                        }
                        continue;
                    }
                    // transverse
                    if half {
                        // inlet/outlet face: a side of the sample or a solid voxel of the slice
                        if o.is_some() || matches!(params.sides, Sides::Wall | Sides::Periodic) {
                            dg2 += 2 * w2; // wall half a voxel away
                            wl2 += 2 * w2;
                            wall_dirs |= 1 << d;
                        }
                        continue;
                    }
                    match o {
                        None => {
                            if t == axis {
                                dg2 += 2 * w2; // no tangential velocity on inlet/outlet planes
                            } else {
                                match params.sides {
                                    Sides::Wall | Sides::Periodic => {
                                        dg2 += 2 * w2;
                                        wl2 += 2 * w2;
                                        wall_dirs |= 1 << d;
                                    }
                                    Sides::Symmetry => {}
                                }
                            }
                        }
                        Some(o) => {
                            if q != NONE {
                                if ghost_of(o) {
                                    dg2 += 2 * w2; // tangential on the outlet plane
                                } else {
                                    dg2 += w2; // neighbour face is a fluid|solid wall face: u_c = 0 there
                                    wl2 += w2;
                                    wf2 += w2;
                                    wf_dirs |= 1 << d;
                                    wall_dirs |= 1 << d;
                                }
                            } else {
                                // X1 = P+d solid; X2 = (P-e_c)+d decides wall face vs. wall at h/2
                                let pw = step(cc, 2 * c).and_then(|w| step(w, d));
                                let x2_fluid = pw.map(&fluid_at).unwrap_or(false);
                                if x2_fluid {
                                    dg2 += w2;
                                    wl2 += w2;
                                    wf2 += w2;
                                    wf_dirs |= 1 << d;
                                    wall_dirs |= 1 << d;
                                } else {
                                    dg2 += 2 * w2;
                                    wl2 += 2 * w2;
                                    wall_dirs |= 1 << d;
                                }
                            }
                        }
                    }
                }
                if dg2 > 31 {
                    return Err(StokesError::InvalidInput(
                        "internal: stencil overflow".into(),
                    ));
                }
                m[idx] |= dg2 << (DIAG_SHIFT + 5 * c);
                walls2[idx][c] = [wl2 as u8, wall_dirs, wf2 as u8, wf_dirs];
            }
        }
        let surface = mask
            .surface
            .as_deref()
            .map(|levels| SurfaceLinks::new(levels, dims, periodic));
        let cell_coord = |i: usize| coord[i].map(usize::from);
        let cell_at = |p: [isize; 3]| -> Option<usize> {
            if (0..3).any(|t| p[t] < 0 || p[t] >= ext[t] as isize) {
                return None;
            }
            let q = at(p.map(|v| v as usize));
            (q != NONE).then_some(q as usize)
        };
        let painted = |p: [isize; 3]| -> bool {
            let inside = (0..3).all(|t| p[t] >= 0 && p[t] < dims[t] as isize);
            inside
                && !mask.pore[linear(dims, p[0] as usize, p[1] as usize, p[2] as usize)]
                && surface.as_ref().is_some_and(|s| s.level_at_voxel(p) > 0.5)
        };
        let closure = Closure {
            nbr: &nbr,
            m: &m,
            walls2: &walls2,
            surface: surface.as_ref(),
            coord: &cell_coord,
            cell_at: &cell_at,
            painted: &painted,
        };
        let mut wall_extra = match params.wall_closure {
            WallClosure::Linear => closure.linear(),
            WallClosure::LocalDuct => DuctFactors::with_shared(|f| closure.duct(f)),
        };
        wall_extra.push([0.0; 3]);
        drop(walls2);
        let n_fluid = (0..n).filter(|&i| m[i] & GHOST == 0).count();
        // the dummy cell: index n, no unknowns, every missing neighbour points at it, so that
        // kernels read a zero instead of branching
        let dummy = n as u32;
        for nb in nbr.iter_mut() {
            for q in nb.iter_mut() {
                if *q == NONE {
                    *q = dummy;
                }
            }
        }
        nbr.push([dummy; 6]);
        m.push(GHOST);
        lin.push(0);
        let n = n + 1;
        Ok(Grid {
            dims,
            axis,
            periodic,
            pressure_drive,
            n,
            n_fluid,
            lin,
            nbr,
            mask: m,
            dropped: n_pore - n_keep,
            self_wrap: [0, 1, 2].map(|c| periodic[c] && ext[c] == 1),
            wall_extra,
        })
    }
}

/// What the wall closures read of the grid under construction.
struct Closure<'a> {
    nbr: &'a [[u32; 6]],
    m: &'a [u32],
    /// Per cell and component: twice the wall part of the diagonal, the wall directions, twice
    /// the part from wall faces a voxel away, and their directions.
    walls2: &'a [[[u8; 4]; 3]],
    surface: Option<&'a SurfaceLinks<'a>>,
    coord: &'a dyn Fn(usize) -> [usize; 3],
    /// The cell at image coordinates (of the extended grid; `None` outside it or in the solid).
    cell_at: &'a dyn Fn([isize; 3]) -> Option<usize>,
    /// Whether the voxel at image coordinates is solid in the mask where the surface says pore
    /// (a retained particle painted into it): the surface's cross-section is not the flow's there.
    painted: &'a dyn Fn([isize; 3]) -> bool,
}

impl Closure<'_> {
    /// Weight of a transverse link of the face (½ on the inlet and outlet faces).
    fn weight(&self, i: usize, c: usize) -> f32 {
        if self.m[i] & half_bit(c) != 0 {
            0.5
        } else {
            1.0
        }
    }

    /// The wall's distance along slot `d` from the surface, or the staircase's.
    fn theta(&self, i: usize, c: usize, d: usize, staircase: f64) -> f64 {
        self.surface
            .and_then(|s| s.theta((self.coord)(i), c, d))
            .unwrap_or(staircase)
    }

    /// The wall's distance along wall slot `d`, where the surface has no crossing the
    /// staircase's: half a voxel to a solid cube's face, one voxel to a wall face (a fluid|solid
    /// face whose zero normal velocity is the tangential no-slip there).
    fn wall_theta(&self, i: usize, c: usize, d: usize) -> f64 {
        let staircase = if self.walls2[i][c][3] & (1 << d) != 0 {
            1.0
        } else {
            0.5
        };
        self.theta(i, c, d, staircase)
    }

    /// The linear (ghost-value) closure: 0 on the staircase; with a surface, each wall link
    /// gets 1/θ instead of the staircase's 2 (wall half a voxel away) or 1 (a wall face one
    /// voxel away).
    fn linear(&self) -> Vec<[f32; 3]> {
        let n = self.m.len();
        let mut extra = vec![[0.0f32; 3]; n];
        if self.surface.is_none() {
            return extra;
        }
        for (i, e) in extra.iter_mut().enumerate() {
            for (c, ec) in e.iter_mut().enumerate() {
                let [w2, dirs, _, _] = self.walls2[i][c];
                if w2 == 0 || self.m[i] & active_bit(c) == 0 {
                    continue;
                }
                let mut coeff = 0.0f32;
                for d in (0..6).filter(|&d| dirs & (1 << d) != 0) {
                    coeff += self.weight(i, c) / self.wall_theta(i, c, d) as f32;
                }
                *ec = coeff - 0.5 * w2 as f32;
            }
        }
        extra
    }

    /// The extra viscous diagonal of every face from the local-duct closure (`wall_closure.rs`):
    /// per component c, the runs of c-faces along the two transverse directions give each face
    /// its local duct, whose factor scales the face's wall terms.
    ///
    /// With a sub-voxel surface each wall link instead gets the exact coefficient of the plane
    /// gap along its own direction ([`plane_wall_coefficient`]), from the walls' distances
    /// beyond both ends of the run. The rectangle's corner cells are not used there: the
    /// surface has no right-angled corners (the smoothing rounds them; a curved wall's steps
    /// are not corners), and at a staircase step they made a smooth wall about 5 % too
    /// resistive (Zick & Homsy spheres). What the closure needs of the flow is only the shape
    /// of the profile along the run, and that is a parabola vanishing at both walls in any
    /// locally unidirectional gap: a plane channel, and every chord of a circular tube.
    fn duct(&self, factors: &mut DuctFactors) -> Vec<[f32; 3]> {
        let (nbr, m, walls2) = (self.nbr, self.m, self.walls2);
        let n = m.len();
        let mut extra = vec![[0.0f32; 3]; n];
        let face = |q: u32, c: usize| q != NONE && m[q as usize] & active_bit(c) != 0;
        // on the staircase: per face and slot, its run for the rectangle factor; with a
        // surface: the run's length, wall flags and wall distances instead
        let (mut runs, mut gaps): ([Vec<Run>; 2], [Vec<Gap>; 2]) = if self.surface.is_some() {
            (
                [Vec::new(), Vec::new()],
                [vec![Gap::default(); n], vec![Gap::default(); n]],
            )
        } else {
            (
                [vec![Run::open(); n], vec![Run::open(); n]],
                [Vec::new(), Vec::new()],
            )
        };
        let mut members: Vec<usize> = Vec::new();
        for c in 0..3 {
            for (slot, t) in (0..3).filter(|&t| t != c).enumerate() {
                let (lo, hi) = (2 * t, 2 * t + 1);
                let runs = &mut runs[slot];
                for r in runs.iter_mut() {
                    *r = Run::open();
                }
                for start in 0..n {
                    if m[start] & active_bit(c) == 0 || face(nbr[start][lo], c) {
                        continue;
                    }
                    members.clear();
                    let mut f = start;
                    loop {
                        members.push(f);
                        let q = nbr[f][hi];
                        if !face(q, c) || q as usize == start {
                            break;
                        }
                        f = q as usize;
                    }
                    // a run that ends without a wall (a symmetry side, the inlet/outlet plane
                    // where the tangential velocity is odd) continues as its mirror image
                    let wall_lo = walls2[start][c][1] & (1 << lo) != 0;
                    let wall_hi = walls2[f][c][1] & (1 << hi) != 0;
                    let len = members.len();
                    if self.surface.is_none() {
                        for (p, &fi) in members.iter().enumerate() {
                            runs[fi] = match (wall_lo, wall_hi) {
                                (true, true) => Run::walls(len, p),
                                (false, true) => Run::walls(2 * len, len + p),
                                (true, false) => Run::walls(2 * len, p),
                                (false, false) => Run::open(),
                            };
                        }
                    }
                    if self.surface.is_some() && (wall_lo || wall_hi) {
                        let gap = Gap {
                            len: len.min(MAX_RUN) as u16,
                            wall_lo,
                            wall_hi,
                            theta: [
                                if wall_lo {
                                    self.wall_theta(start, c, lo)
                                } else {
                                    0.5
                                } as f32,
                                if wall_hi {
                                    self.wall_theta(f, c, hi)
                                } else {
                                    0.5
                                } as f32,
                            ],
                        };
                        gaps[slot][start] = gap;
                        gaps[slot][f] = gap;
                    }
                }
            }
            for i in 0..n {
                let w2 = walls2[i][c][0];
                if w2 == 0 || m[i] & active_bit(c) == 0 {
                    continue;
                }
                if self.surface.is_none() {
                    let g = factors.factor(runs[0][i], runs[1][i]);
                    // a wall face a voxel away (coefficient 1 in the linear closure) ends the
                    // run in the face's plane at the solid cube's edge, half a voxel away, as the
                    // duct model has it: a half-voxel wall (coefficient 2) before the factor
                    let total = w2 as f32 + walls2[i][c][2] as f32;
                    extra[i][c] = 0.5 * (g * total - w2 as f32);
                    continue;
                }
                let dirs = walls2[i][c][1];
                let mut coeff = 0.0f64;
                for (slot, t) in (0..3).filter(|&t| t != c).enumerate() {
                    let gap = gaps[slot][i];
                    for (end, d) in [(0usize, 2 * t), (1, 2 * t + 1)] {
                        if dirs & (1 << d) == 0 {
                            continue;
                        }
                        let theta = f64::from(gap.theta[end]);
                        coeff += if gap.wall_lo && gap.wall_hi {
                            plane_wall_coefficient(
                                theta,
                                f64::from(gap.theta[1 - end]),
                                gap.len as usize,
                            )
                        } else {
                            plane_wall_coefficient(theta, theta, 2 * gap.len as usize)
                        };
                    }
                }
                extra[i][c] = self.weight(i, c) * coeff as f32;
            }
            if let Some(surface) = self.surface {
                self.calibrate_sections(surface, c, &mut extra);
                for (i, e) in extra.iter_mut().enumerate() {
                    let w2 = walls2[i][c][0];
                    if w2 != 0 && m[i] & active_bit(c) != 0 {
                        e[c] -= 0.5 * w2 as f32;
                    }
                }
            }
        }
        extra
    }

    /// Scales the in-plane wall coefficients of every confined section of component `c` (the
    /// faces of one slice linked through their transverse neighbours, closed by walls the
    /// surface crosses, at most `MAX_SPAN` cells across) by the factor that gives the section
    /// the flux of its own cross-section (`section.rs`). `extra` holds the weighted in-plane
    /// wall coefficients, before the staircase's part is taken off.
    fn calibrate_sections(&self, surface: &SurfaceLinks, c: usize, extra: &mut [[f32; 3]]) {
        let (nbr, m, walls2) = (self.nbr, self.m, self.walls2);
        let n = m.len();
        let face = |q: u32| q != NONE && m[q as usize] & active_bit(c) != 0;
        let [t1, t2] = match c {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let slots = [2 * t1, 2 * t1 + 1, 2 * t2, 2 * t2 + 1];
        let mut seen = vec![false; n];
        let mut members: Vec<usize> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        let mut batch: Vec<(Vec<usize>, Section)> = Vec::with_capacity(BATCH);
        for start in 0..n {
            if seen[start] || !face(start as u32) {
                continue;
            }
            members.clear();
            seen[start] = true;
            stack.push(start);
            let weight = self.weight(start, c);
            let mut confined = true;
            while let Some(f) = stack.pop() {
                let cf = (self.coord)(f);
                if confined {
                    members.push(f);
                    confined = members.len() <= MAX_SPAN * MAX_SPAN && self.weight(f, c) == weight;
                }
                for d in slots {
                    let q = nbr[f][d];
                    if face(q) {
                        if !seen[q as usize] {
                            seen[q as usize] = true;
                            stack.push(q as usize);
                        }
                        // a link that wraps around a periodic side is not the plane's
                        let t = d / 2;
                        let step = if d % 2 == 1 { 1 } else { -1 };
                        let cq = (self.coord)(q as usize);
                        confined &= cq[t] as isize - cf[t] as isize == step;
                    } else {
                        // a wall link (where the surface does not cross it, the fine
                        // cross-section shows whether the pore goes on: see `fine_flux`)
                        confined &= walls2[f][c][1] & (1 << d) != 0;
                    }
                }
            }
            if !confined {
                continue;
            }
            let coords: Vec<[usize; 3]> = members.iter().map(|&f| (self.coord)(f)).collect();
            let lo = [t1, t2].map(|t| coords.iter().map(|p| p[t]).min().unwrap_or(0));
            let hi = [t1, t2].map(|t| coords.iter().map(|p| p[t]).max().unwrap_or(0));
            if hi[0] - lo[0] >= MAX_SPAN || hi[1] - lo[1] >= MAX_SPAN {
                continue;
            }
            let nodes = [hi[0] - lo[0] + 5, hi[1] - lo[1] + 5];
            let slice = coords[0][c] as isize;
            // image coordinates of node (a, b): the box of the faces and 2 voxels around it
            let node = |a: usize, b: usize| {
                let mut cc = [0isize; 3];
                cc[c] = slice;
                cc[t1] = lo[0] as isize - 2 + a as isize;
                cc[t2] = lo[1] as isize - 2 + b as isize;
                cc
            };
            // the level fields at the centres of the faces' back and front voxels
            let ends = [1isize, 0].map(|back| {
                (0..surface.fields())
                    .map(|field| {
                        let mut v = Vec::with_capacity(nodes[0] * nodes[1]);
                        for a in 0..nodes[0] {
                            for b in 0..nodes[1] {
                                let mut cc = node(a, b);
                                cc[c] -= back;
                                v.push(surface.voxel_level(field, cc));
                            }
                        }
                        v
                    })
                    .collect()
            });
            let mut other_faces = vec![false; nodes[0] * nodes[1]];
            let mut painted = false;
            for a in 0..nodes[0] {
                for b in 0..nodes[1] {
                    let cc = node(a, b);
                    other_faces[a * nodes[1] + b] =
                        (self.cell_at)(cc).is_some_and(|q| face(q as u32) && !members.contains(&q));
                    let mut back = cc;
                    back[c] -= 1;
                    painted |= (self.painted)(cc) || (self.painted)(back);
                }
            }
            if painted {
                // a clogged voxel in the box: the level there is still the clean rock's
                continue;
            }
            let section = Section {
                nodes,
                ends,
                other_faces,
                faces: coords
                    .iter()
                    .map(|p| [p[t1] - lo[0] + 2, p[t2] - lo[1] + 2])
                    .collect(),
                coeff: members
                    .iter()
                    .map(|&f| f64::from(extra[f][c] / weight))
                    .collect(),
            };
            batch.push((members.clone(), section));
            if batch.len() == BATCH {
                apply_scales(&mut batch, c, extra);
            }
        }
        apply_scales(&mut batch, c, extra);
    }
}

/// Sections whose fine problems are solved at once, in parallel (each a pure function of its
/// section: the result does not depend on the thread count).
const BATCH: usize = 512;

/// Solves the sections of `batch` and scales their faces' wall coefficients of component `c`.
fn apply_scales(batch: &mut Vec<(Vec<usize>, Section)>, c: usize, extra: &mut [[f32; 3]]) {
    use rayon::prelude::*;
    let scales: Vec<Option<f64>> = batch.par_iter().map(|(_, s)| s.scale()).collect();
    for ((members, _), s) in batch.iter().zip(scales) {
        if let Some(s) = s {
            for &f in members {
                extra[f][c] *= s as f32;
            }
        }
    }
    batch.clear();
}

/// A run of faces along one direction as the sub-voxel duct closure needs it.
#[derive(Clone, Copy, Default)]
struct Gap {
    len: u16,
    wall_lo: bool,
    wall_hi: bool,
    /// Distance of the wall beyond the first and the last face of the run, cells.
    theta: [f32; 2],
}

/// Pore voxels that lie on a face-connected path carrying flow along `axis`: connected to both
/// the inlet and the outlet slice (pressure drop), or belonging to a cluster that wraps around
/// the periodic axis (body force).
fn percolating(
    mask: &PoreMask,
    axis: usize,
    periodic: [bool; 3],
    pressure_drive: bool,
) -> Result<Vec<bool>, StokesError> {
    let dims = mask.dims;
    let nv = dims[0] * dims[1] * dims[2];
    let n_pore = mask.pore.iter().filter(|&&p| p).count();
    let not_perc = |what: &str| StokesError::NotPercolating {
        axis: crate::geom::Axis::from_index(axis).name().to_string(),
        pore: n_pore,
        what: what.to_string(),
    };
    let stride = [1usize, dims[0], dims[0] * dims[1]];
    // neighbour of linear index l in direction d; returns (index, wrap count along axis)
    let step = |l: usize, d: usize| -> Option<(usize, i32)> {
        let t = d / 2;
        let c = (l / stride[t]) % dims[t];
        if d % 2 == 1 {
            if c + 1 < dims[t] {
                Some((l + stride[t], 0))
            } else if periodic[t] && dims[t] > 1 {
                Some((l - c * stride[t], if t == axis { 1 } else { 0 }))
            } else if periodic[t] && t == axis {
                Some((l, 1))
            } else {
                None
            }
        } else if c > 0 {
            Some((l - stride[t], 0))
        } else if periodic[t] && dims[t] > 1 {
            Some((
                l + (dims[t] - 1) * stride[t],
                if t == axis { -1 } else { 0 },
            ))
        } else if periodic[t] && t == axis {
            Some((l, -1))
        } else {
            None
        }
    };
    let axis_coord = |l: usize| (l / stride[axis]) % dims[axis];
    if pressure_drive {
        let flood = |start_slice: usize| -> Vec<bool> {
            let mut seen = vec![false; nv];
            let mut stack: Vec<usize> = Vec::new();
            for l in 0..nv {
                if mask.pore[l] && axis_coord(l) == start_slice {
                    seen[l] = true;
                    stack.push(l);
                }
            }
            while let Some(l) = stack.pop() {
                for d in 0..6 {
                    if let Some((q, _)) = step(l, d) {
                        if mask.pore[q] && !seen[q] {
                            seen[q] = true;
                            stack.push(q);
                        }
                    }
                }
            }
            seen
        };
        let a = flood(0);
        let b = flood(dims[axis] - 1);
        let keep: Vec<bool> = a.iter().zip(&b).map(|(x, y)| *x && *y).collect();
        if !keep.iter().any(|&k| k) {
            return Err(not_perc("the inlet face to the outlet face"));
        }
        Ok(keep)
    } else {
        let mut wind = vec![i32::MIN; nv];
        let mut keep = vec![false; nv];
        let mut comp: Vec<usize> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        for s in 0..nv {
            if !mask.pore[s] || wind[s] != i32::MIN {
                continue;
            }
            comp.clear();
            wind[s] = 0;
            stack.push(s);
            let mut perc = false;
            while let Some(l) = stack.pop() {
                comp.push(l);
                for d in 0..6 {
                    if let Some((q, dw)) = step(l, d) {
                        if !mask.pore[q] {
                            continue;
                        }
                        let w = wind[l] + dw;
                        if wind[q] == i32::MIN {
                            wind[q] = w;
                            stack.push(q);
                        } else if wind[q] != w {
                            perc = true;
                        }
                    }
                }
            }
            if perc {
                for &l in &comp {
                    keep[l] = true;
                }
            }
        }
        if !keep.iter().any(|&k| k) {
            return Err(not_perc("around the periodic axis"));
        }
        Ok(keep)
    }
}

#[cfg(test)]
mod unit {
    use super::*;
    use crate::native::stokes::tests::mask_from;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 3, 3), 63);
        assert_eq!(morton(2, 0, 0) >> 3, morton(1, 0, 0));
    }

    #[test]
    fn faces_ghosts_and_dropped_voxels() {
        // 4x3x3 open duct along x with one isolated voxel in a corner
        let mask = mask_from([4, 3, 3], 1.0, |i, j, k| {
            (j == 1 && k == 1) || (i == 3 && j == 2 && k == 2)
        });
        let g = Grid::build(&mask, &StokesParams::default()).unwrap();
        assert_eq!(g.n_fluid, 4);
        assert_eq!(g.dropped, 1);
        assert_eq!(g.n, 4 + 1 + 1); // + outlet ghost + dummy
        let ghosts = (0..g.n - 1).filter(|&i| g.is_ghost(i)).count();
        assert_eq!(ghosts, 1);
        // every x face is an unknown (inlet half, 3 interior, outlet half), no y/z face
        let ax: usize = (0..g.n).filter(|&i| g.mask[i] & active_bit(0) != 0).count();
        assert_eq!(ax, 5);
        let halves = (0..g.n).filter(|&i| g.mask[i] & half_bit(0) != 0).count();
        assert_eq!(halves, 2);
        for i in 0..g.n {
            assert_eq!(g.mask[i] & (active_bit(1) | active_bit(2)), 0);
        }
        // a 1x1 tube: every x face sees four walls half a voxel away (diag 4·2) plus the axial part
        let inner = (0..g.n)
            .find(|&i| !g.is_ghost(i) && g.mask[i] & half_bit(0) == 0)
            .unwrap();
        assert_eq!(g.d2(inner, 0), 2 * (8 + 2));
    }

    #[test]
    fn periodic_winding_detects_percolation() {
        // a closed ring that touches both x faces but does not wrap: not percolating
        let mask = mask_from([6, 6, 1], 1.0, |i, j, _| {
            (j == 1 && (1..=4).contains(&i))
                || (j == 4 && (1..=4).contains(&i))
                || ((i == 1 || i == 4) && (1..=4).contains(&j))
        });
        let p = StokesParams {
            drive: Drive::BodyForce { pa_per_m: 1.0 },
            ..Default::default()
        };
        assert!(matches!(
            Grid::build(&mask, &p),
            Err(StokesError::NotPercolating { .. })
        ));
        // a straight channel through the periodic face percolates
        let mask = mask_from([6, 6, 1], 1.0, |_, j, _| j == 2);
        assert!(Grid::build(&mask, &p).is_ok());
    }
}
