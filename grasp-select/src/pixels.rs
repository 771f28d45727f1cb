//! A pixel → point index stored over the bounding box of the pixels it
//! holds (a target covers a small part of the image: no full-size table to
//! clear per selection).

/// Maps image pixels inside a box to indices of a point list.
#[derive(Debug, Clone)]
pub(crate) struct PixelIndex {
    x0: usize,
    y0: usize,
    bw: usize,
    bh: usize,
    data: Vec<u32>,
}

impl PixelIndex {
    /// No point at this pixel.
    pub(crate) const NONE: u32 = u32::MAX;

    /// An empty index over columns `x0..=x1`, rows `y0..=y1` (no pixel when
    /// `x0 > x1` or `y0 > y1`).
    pub(crate) fn new(x0: usize, y0: usize, x1: usize, y1: usize) -> Self {
        let (bw, bh) = if x0 > x1 || y0 > y1 { (0, 0) } else { (x1 - x0 + 1, y1 - y0 + 1) };
        PixelIndex { x0, y0, bw, bh, data: vec![Self::NONE; bw * bh] }
    }

    /// The point index at pixel `(x, y)`, [`Self::NONE`] outside the box.
    #[inline]
    pub(crate) fn get(&self, x: i64, y: i64) -> u32 {
        let (bx, by) = (x - self.x0 as i64, y - self.y0 as i64);
        if bx < 0 || by < 0 || bx >= self.bw as i64 || by >= self.bh as i64 {
            return Self::NONE;
        }
        self.data[by as usize * self.bw + bx as usize]
    }

    /// Sets the point index of a pixel inside the box.
    pub(crate) fn set(&mut self, x: usize, y: usize, k: u32) {
        self.data[(y - self.y0) * self.bw + (x - self.x0)] = k;
    }

    /// The box `(x0, y0, x1, y1)`, inclusive; `None` when empty.
    pub(crate) fn bbox(&self) -> Option<(usize, usize, usize, usize)> {
        (self.bw > 0).then(|| (self.x0, self.y0, self.x0 + self.bw - 1, self.y0 + self.bh - 1))
    }
}
