//! Cell list: particles binned on a uniform grid (counting sort, stable), for pair searches.

/// Particles sorted into cubic cells of edge ≥ the largest interaction range.
#[derive(Clone, Debug, Default)]
pub struct CellList {
    origin: [f64; 3],
    inv_cell: f64,
    dims: [usize; 3],
    /// `start[c]..start[c+1]` indexes `items` for cell c.
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl CellList {
    /// Rebuilds for `positions` with cells of edge ≥ `range` (m). The grid spans the particles'
    /// bounding box; the edge grows when needed to keep the cell count near the particle count.
    pub fn rebuild(&mut self, positions: &[[f64; 3]], range: f64) {
        let n = positions.len();
        self.items.clear();
        self.cell_of.clear();
        if n == 0 {
            self.start.clear();
            self.start.push(0);
            self.dims = [1; 3];
            return;
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let mut cell = range.max(1e-300);
        let max_cells = (8 * n + 4096) as f64;
        loop {
            let c: f64 = (0..3)
                .map(|k| ((hi[k] - lo[k]) / cell).floor() + 1.0)
                .product();
            if c <= max_cells {
                break;
            }
            cell *= 1.26;
        }
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        self.dims = std::array::from_fn(|k| ((hi[k] - lo[k]) / cell).floor() as usize + 1);
        let nc = self.dims[0] * self.dims[1] * self.dims[2];
        self.start.clear();
        self.start.resize(nc + 1, 0);
        for p in positions {
            let c = self.cell_index(self.coords(*p));
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..nc {
            self.start[c + 1] += self.start[c];
        }
        self.items.resize(n, 0);
        let mut fill: Vec<u32> = self.start[..nc].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    #[inline]
    fn coords(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|k| {
            let c = ((p[k] - self.origin[k]) * self.inv_cell).floor();
            (c.max(0.0) as usize).min(self.dims[k] - 1)
        })
    }

    #[inline]
    fn cell_index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Calls `f(j)` for every particle j in the 27 cells around `p` (including the particle at
    /// `p` itself), in a fixed order.
    #[inline]
    pub fn for_each_near(&self, p: [f64; 3], mut f: impl FnMut(usize)) {
        let c = self.coords(p);
        let r = |k: usize| c[k].saturating_sub(1)..=(c[k] + 1).min(self.dims[k] - 1);
        for z in r(2) {
            for y in r(1) {
                for x in r(0) {
                    let ci = self.cell_index([x, y, z]);
                    for &j in &self.items[self.start[ci] as usize..self.start[ci + 1] as usize] {
                        f(j as usize);
                    }
                }
            }
        }
    }
}
