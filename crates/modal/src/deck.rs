//! Interpolation of the deck mode shapes between deck-axis nodes, at moving contacts and at
//! fixed deck load points.
//!
//! Along the element between the two deck nodes `a`, `b` that bracket `x`
//! (`s = (x − x_a)/L`, `L = x_b − x_a`):
//!
//! * bending is cubic Hermite (the exact interpolation of a prismatic Euler–Bernoulli
//!   element under end loads): `N1 = 1 − 3s² + 2s³`, `N2 = L(s − 2s² + s³)`,
//!   `N3 = 3s² − 2s³`, `N4 = L(s³ − s²)` (Przemieniecki, Theory of Matrix Structural
//!   Analysis, §5.4); in a right-handed frame the slopes are `dw/dx = −ry` and
//!   `dv/dx = +rz`, so
//!   `w = N1 uz_a − N2 ry_a + N3 uz_b − N4 ry_b` and `v = N1 uy_a + N2 rz_a + N3 uy_b + N4 rz_b`;
//! * torsion `rx` (and axial `ux`) is linear: `rx = (1 − s) rx_a + s rx_b`;
//! * a point at `y` across the deck and `h` above the axis (the road surface, `h =`
//!   `BridgeLayout::road_above_axis`) moves with the rigid cross-section: a rotation `rx`
//!   about +x moves the point `(y, h)` by `(−h rx, +y rx)`, so
//!   `w_point = w_axis + y rx` and `v_point = v_axis − h rx`.
//!
//! For a point this gives one row per displacement component over the modes, `Φ_v[m]` and
//! `Φ_w[m]` (the point's displacement per unit modal coordinate). Motion is `v = Φ_v · q`;
//! the modal force of a point force is its transpose, `f[m] += Fy Φ_v[m] + Fz Φ_w[m]`, which
//! makes the mapping work-consistent (Σ F·v̇ = Σ f·q̇ exactly).
//!
//! A point outside `[x of the first deck node, x of the last deck node]` is off the bridge
//! (INTERFACE.md "fleet": rigid road): zero motion, no force.

use crate::basis::{ModalBasis, DOFS_PER_NODE};
use crate::error::Error;
use vbww_aligned::AlignedVec;

/// DOFs kept per deck node in the interpolation table, in this order.
pub(crate) const TABLE_DOFS: [usize; 5] = [1, 2, 3, 4, 5]; // uy, uz, rx, ry, rz
pub(crate) const T_UY: usize = 0;
pub(crate) const T_UZ: usize = 1;
pub(crate) const T_RX: usize = 2;
pub(crate) const T_RY: usize = 3;
pub(crate) const T_RZ: usize = 4;
const TD: usize = TABLE_DOFS.len();
/// Number of nodal values per deck node in the interpolation table.
pub const NODE_DOFS: usize = TD;

/// Where a point lies on the deck and its interpolation weights; depends on `x` only.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeckWeights {
    /// Whether the point lies on the deck (between the first and last deck node).
    pub on_deck: bool,
    /// Index of the left node `a` of the element (the right node is `a + 1`).
    pub element: usize,
    /// Hermite functions `[N1, N2, N3, N4]`, with the element length in `N2`, `N4`.
    pub hermite: [f64; 4],
    /// Local coordinate `s` in [0, 1]: the linear weights are `1 − s` and `s`.
    pub s: f64,
}

/// Coefficients of a point's `v` and `w` on the ten nodal values
/// `[uy, uz, rx, ry, rz]` of node `a` then node `b`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointCoefficients {
    pub v: [f64; 2 * TD],
    pub w: [f64; 2 * TD],
    pub rx: [f64; 2 * TD],
}

/// The deck mode shapes arranged for interpolation: for node `n`, table DOF `k`
/// ([`TABLE_DOFS`]) and mode `m`, `table[(n * 5 + k) * stride + m]`, so the ten vectors a
/// point needs (both nodes of its element) are one contiguous block. The stride is the
/// mode count rounded up to a multiple of [`MODE_PADDING`], the padding zero, so that the
/// step kernels run over whole SIMD chunks.
#[derive(Debug, Clone)]
pub struct DeckInterpolator {
    x: Vec<f64>,
    modes: usize,
    stride: usize,
    table: AlignedVec,
}

/// Mode vectors inside the stepper are padded with zeros to a multiple of this length.
pub const MODE_PADDING: usize = crate::kernels::LANES;

/// `modes` rounded up to a multiple of [`MODE_PADDING`].
pub fn padded(modes: usize) -> usize {
    modes.div_ceil(MODE_PADDING) * MODE_PADDING
}

impl DeckInterpolator {
    /// Builds the table from a validated basis (first `modes` modes).
    pub fn new(basis: &ModalBasis, modes: usize) -> Result<Self, Error> {
        basis.validate()?;
        if modes == 0 || modes > basis.mode_count() {
            return Err(crate::error::invalid(
                "modes",
                modes,
                &format!("must lie in 1..={}", basis.mode_count()),
            ));
        }
        let deck = &basis.deck;
        let nodes = deck.nodes.len();
        let stride = padded(modes);
        let mut table = vec![0.0; nodes * TD * stride];
        for n in 0..nodes {
            for (k, &dof) in TABLE_DOFS.iter().enumerate() {
                for m in 0..modes {
                    table[(n * TD + k) * stride + m] =
                        deck.shapes[(m * nodes + n) * DOFS_PER_NODE + dof];
                }
            }
        }
        Ok(Self {
            x: deck.nodes.iter().map(|p| p[0]).collect(),
            modes,
            stride,
            table: AlignedVec::from_slice(&table),
        })
    }

    /// Number of modes in the table.
    pub fn mode_count(&self) -> usize {
        self.modes
    }

    /// Length of the (zero-padded) mode vectors of the table.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// x of the first and the last deck node: the extent of the deck.
    pub fn extent(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// The weights of a point at `x`; off the deck (or `x` not finite) gives
    /// `on_deck = false`.
    pub fn weights(&self, x: f64) -> DeckWeights {
        self.weights_near(x, usize::MAX)
    }

    /// [`Self::weights`], trying the element `hint` and its neighbours before a binary
    /// search (a moving contact stays in or next to its element from one step to the
    /// next). The element is the same as without the hint: the one with
    /// `x_a <= x < x_(a+1)`, the last one for `x` at the last node.
    pub fn weights_near(&self, x: f64, hint: usize) -> DeckWeights {
        let (first, last) = self.extent();
        if !(x >= first && x <= last) {
            return DeckWeights::default();
        }
        let elements = self.x.len() - 1;
        let holds =
            |e: usize| e < elements && self.x[e] <= x && (x < self.x[e + 1] || e + 1 == elements);
        let a = if holds(hint) {
            hint
        } else if hint > 0 && holds(hint - 1) {
            hint - 1
        } else if hint < elements && holds(hint + 1) {
            hint + 1
        } else {
            // First node strictly right of x, minus one; x == last falls in the last element.
            self.x.partition_point(|&xn| xn <= x).min(elements) - 1
        };
        let length = self.x[a + 1] - self.x[a];
        let s = ((x - self.x[a]) / length).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        DeckWeights {
            on_deck: true,
            element: a,
            hermite: [
                1.0 - 3.0 * s2 + 2.0 * s3,
                length * (s - 2.0 * s2 + s3),
                3.0 * s2 - 2.0 * s3,
                length * (s3 - s2),
            ],
            s,
        }
    }

    /// The coefficients of `v`, `w` at a point `y` across and `height` above the axis, and
    /// of `rx`, on the ten nodal values of its element (module docs for the formulas).
    pub fn coefficients(weights: &DeckWeights, y: f64, height: f64) -> PointCoefficients {
        let [n1, n2, n3, n4] = weights.hermite;
        let (la, lb) = (1.0 - weights.s, weights.s);
        let mut v = [0.0; 2 * TD];
        let mut w = [0.0; 2 * TD];
        let mut rx = [0.0; 2 * TD];
        for (node, (hv, hs, lin)) in [(n1, n2, la), (n3, n4, lb)].into_iter().enumerate() {
            let o = node * TD;
            v[o + T_UY] = hv;
            v[o + T_RZ] = hs; // dv/dx = +rz
            v[o + T_RX] = -height * lin; // v = v_axis − h rx
            w[o + T_UZ] = hv;
            w[o + T_RY] = -hs; // dw/dx = −ry
            w[o + T_RX] = y * lin; // w = w_axis + y rx
            rx[o + T_RX] = lin;
        }
        PointCoefficients { v, w, rx }
    }

    /// The block of ten mode vectors of an element: `[uy, uz, rx, ry, rz]` of node `a`, then
    /// of node `a + 1`, each [`Self::stride`] long.
    pub(crate) fn element_block(&self, element: usize) -> &[f64] {
        let start = element * TD * self.stride;
        &self.table[start..start + 2 * TD * self.stride]
    }

    /// The five mode vectors `[uy, uz, rx, ry, rz]` of deck node `node`, each
    /// [`Self::stride`] long.
    pub(crate) fn node_block(&self, node: usize) -> &[f64] {
        let start = node * TD * self.stride;
        &self.table[start..start + TD * self.stride]
    }

    /// The modal rows of a point: `row_v[m]`, `row_w[m]` (and `row_rx[m]`) are the point's
    /// displacements per unit modal coordinate `m`, for the first `min(len, stride)` entries
    /// of the slices (entries past the mode count are zero). Off the deck the rows are zero.
    pub fn rows(
        &self,
        weights: &DeckWeights,
        y: f64,
        height: f64,
        row_v: &mut [f64],
        row_w: &mut [f64],
        row_rx: &mut [f64],
    ) {
        let m = row_v
            .len()
            .min(row_w.len())
            .min(row_rx.len())
            .min(self.stride);
        let (row_v, row_w, row_rx) = (&mut row_v[..m], &mut row_w[..m], &mut row_rx[..m]);
        row_v.fill(0.0);
        row_w.fill(0.0);
        row_rx.fill(0.0);
        if !weights.on_deck {
            return;
        }
        let c = Self::coefficients(weights, y, height);
        let block = self.element_block(weights.element);
        let stride = self.stride;
        for k in 0..2 * TD {
            let vector = &block[k * stride..k * stride + m];
            for i in 0..m {
                row_v[i] += c.v[k] * vector[i];
                row_w[i] += c.w[k] * vector[i];
                row_rx[i] += c.rx[k] * vector[i];
            }
        }
    }
}
