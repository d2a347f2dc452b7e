//! Building the corridor QP: the segments' directions, the frames of the unknowns,
//! the Hermite parametrisation with its Jacobi scaling, the cost and its
//! normalisation, and the corridor rows (the module docs of [`super`] describe the
//! formulation).

use clarabel::algebra::CscMatrix;
use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::PlanRequest;
use crate::polynomial;
use crate::request::CorridorMode;
use crate::scaling::Scaling;

/// Where an unknown enters a segment: the local Hermite index and the factor from
/// the unknown to the `τ`-datum (time power times Jacobi scale).
#[derive(Debug, Clone, Copy)]
pub(super) struct Entry {
    pub(super) segment: usize,
    pub(super) local: usize,
    pub(super) factor: f64,
}

/// One unknown: a component of a knot derivative or of a bubble coefficient along
/// a direction of one of the [`CorridorQp`]'s frames.
#[derive(Debug, Clone, Copy)]
pub(super) struct Unknown {
    pub(super) frame: usize,
    pub(super) component: usize,
    /// One entry for bubbles and end knots, two for interior knots (segment `j − 1` first).
    pub(super) entries: [Option<Entry>; 2],
}

/// One constrained segment: its rows and their geometry.
#[derive(Debug, Clone)]
pub(super) struct CorridorRows {
    /// Scaled width `δᵢ / L`; the lifted unknowns are `ξ / δ̃ᵢ`.
    pub(super) delta: f64,
    /// First equality row (lifted formulation).
    pub(super) first_eq: usize,
    /// First inequality row, counted from the first inequality.
    pub(super) first_ineq: usize,
    /// `I − u uᵀ`.
    pub(super) projection: Matrix3<f64>,
    /// An orthonormal basis `e₁, e₂` of the plane perpendicular to `u`.
    pub(super) basis: [Vector3<f64>; 2],
    /// Components `a` of `d` that are not identically zero.
    pub(super) axes: Vec<usize>,
}

/// Dot products of frame directions below this are structural zeros (the
/// directions are unit vectors; those meant to be orthogonal are built so).
pub(super) const DOT_EPS: f64 = 1e-13;

/// A knot frame `(nⱼ, uⱼ, uⱼ₋₁)` is used only while `|uⱼ₋₁ · uⱼ|` is at most this:
/// the Gram matrix of its directions then has a condition number of at most
/// `(1 + 0.9) / (1 − 0.9) = 19`.
pub(super) const SKEW_LIMIT: f64 = 0.9;

/// The segments' directions `uᵢ` (4.23) and widths, and which carry a corridor.
pub(super) struct Segments {
    /// `uᵢ`, `None` for a segment of zero length.
    pub(super) direction: Vec<Option<Vector3<f64>>>,
    /// `δᵢ`, m; infinite without a corridor.
    pub(super) widths: Vec<f64>,
    /// The segments with a finite width and a direction, ascending.
    pub(super) constrained: Vec<usize>,
}

impl Segments {
    pub(super) fn new(request: &PlanRequest) -> Self {
        let m = request.segment_count();
        let direction: Vec<Option<Vector3<f64>>> = (0..m)
            .map(|i| (request.waypoints[i + 1] - request.waypoints[i]).try_normalize(0.0))
            .collect();
        let widths: Vec<f64> = match &request.corridor {
            Some(w) => w.clone(),
            None => vec![f64::INFINITY; m],
        };
        let constrained: Vec<usize> = (0..m)
            .filter(|i| widths[*i].is_finite() && direction[*i].is_some())
            .collect();
        Self {
            direction,
            widths,
            constrained,
        }
    }
}

/// The directions of the unknowns (module docs, "Sparsity") and the offset bases.
pub(super) struct Frames {
    /// Column `c` of frame `f` is the direction of component `c`; frame 0 is the identity.
    pub(super) frames: Vec<Matrix3<f64>>,
    /// The frame of each knot's derivative unknowns.
    pub(super) knot: Vec<usize>,
    /// The frame of each segment's bubble unknowns.
    pub(super) bubble: Vec<usize>,
    /// Per segment, the orthonormal basis `e₁, e₂` of the plane ⊥ `uᵢ` (zero without a corridor).
    pub(super) basis: Vec<[Vector3<f64>; 2]>,
}

impl Frames {
    pub(super) fn new(request: &PlanRequest, segments: &Segments, lifted: bool) -> Self {
        let m = request.segment_count();
        let bubbles = request.degree + 1 - 2 * request.derivative;
        let direction = &segments.direction;
        let mut is_constrained = vec![false; m];
        for i in &segments.constrained {
            is_constrained[*i] = true;
        }
        // Lifted: an interior knot j starting a constrained segment gets a frame
        // of three unit vectors containing nⱼ ⊥ uⱼ₋₁, uⱼ, and segment i's offset basis
        // starts with nᵢ₊₁, so that each offset row touches few knot unknowns. If the
        // segment before is constrained too, the frame is the skew (nⱼ, uⱼ, uⱼ₋₁): the
        // offsets of segment j − 1 (⊥ uⱼ₋₁) then depend only on the components along nⱼ
        // and uⱼ, those of segment j (⊥ uⱼ) only on those along nⱼ and uⱼ₋₁. Otherwise,
        // and when uⱼ₋₁ and uⱼ are too close to parallel for a skew frame, it is the
        // orthonormal (nⱼ, uⱼ × nⱼ, uⱼ).
        // (Only for sampled corridors: the Bernstein rows of guaranteed ones touch one
        // knot each already, and the rotated frames would only make P denser.)
        let use_frames = lifted && request.corridor_mode == CorridorMode::Sampled;
        let mut frames = vec![Matrix3::identity()];
        let mut knot_frame = vec![0usize; m + 1];
        let mut normal: Vec<Option<Vector3<f64>>> = vec![None; m + 1];
        if use_frames {
            for j in 1..m {
                let Some(u) = direction[j].filter(|_| is_constrained[j]) else {
                    continue;
                };
                let cross = direction[j - 1].map(|prev| prev.cross(&u));
                let nj = match cross {
                    Some(c) if c.norm() > 1e-6 => c / c.norm(),
                    _ => perpendicular_basis(&u)[0],
                };
                let skew_partner = direction[j - 1]
                    .filter(|prev| is_constrained[j - 1] && prev.dot(&u).abs() <= SKEW_LIMIT);
                frames.push(match skew_partner {
                    Some(prev) => Matrix3::from_columns(&[nj, u, prev]),
                    None => Matrix3::from_columns(&[nj, u.cross(&nj), u]),
                });
                knot_frame[j] = frames.len() - 1;
                normal[j] = Some(nj);
            }
        }
        let mut basis: Vec<[Vector3<f64>; 2]> = vec![[Vector3::zeros(); 2]; m];
        let mut bubble_frame = vec![0usize; m];
        for &i in &segments.constrained {
            let Some(u) = direction[i] else { continue };
            let candidate = normal[i + 1]
                .map(|nn| nn - u * nn.dot(&u))
                .filter(|v| v.norm() > 0.1);
            basis[i] = match candidate {
                Some(v) => {
                    let e1 = v / v.norm();
                    [e1, u.cross(&e1)]
                }
                None => perpendicular_basis(&u),
            };
            if use_frames && bubbles > 0 {
                frames.push(Matrix3::from_columns(&[basis[i][0], basis[i][1], u]));
                bubble_frame[i] = frames.len() - 1;
            }
        }
        Self {
            frames,
            knot: knot_frame,
            bubble: bubble_frame,
            basis,
        }
    }

    /// The direction of unknown `v`.
    pub(super) fn direction(&self, v: &Unknown) -> Vector3<f64> {
        self.frames[v.frame].column(v.component).into_owned()
    }

    /// The dot product of the directions of `a` and `b`, with structural zeros exact.
    fn dot(&self, a: &Unknown, b: &Unknown) -> f64 {
        if a.frame == b.frame && a.component == b.component {
            1.0
        } else {
            let d = self.frames[a.frame]
                .column(a.component)
                .dot(&self.frames[b.frame].column(b.component));
            if d.abs() < DOT_EPS { 0.0 } else { d }
        }
    }
}

/// The Hermite parametrisation: the fixed data `(m, n + 1)` in scaled world
/// coordinates (positions and fixed end derivatives, `τ` units) and the unknowns,
/// knot `j` (three components of each free derivative) then the bubbles of segment `j`.
// `component` indexes the entries of `fixed`, not `fixed` (clippy misreads it).
#[allow(clippy::needless_range_loop)]
pub(super) fn parametrise(
    request: &PlanRequest,
    scaling: &Scaling,
    scaled: &[f64],
    frames: &Frames,
) -> (Vec<Vector3<f64>>, Vec<Unknown>) {
    let m = request.segment_count();
    let k = request.derivative;
    let n1 = request.degree + 1;
    let bubbles = n1 - 2 * k;
    let mut fixed = vec![Vector3::zeros(); m * n1];
    let mut unknowns: Vec<Unknown> = Vec::new();
    for j in 0..=m {
        let position = scaling.position(&request.waypoints[j]);
        if j > 0 {
            fixed[(j - 1) * n1 + k] = position;
        }
        if j < m {
            fixed[j * n1] = position;
        }
        for component in 0..3 {
            for r in 1..k {
                let given = match j {
                    0 => request.start.get(r, component),
                    _ if j == m => request.end.get(r, component),
                    _ => None,
                };
                let mut entries = [None, None];
                for (side, (i, local)) in
                    [(j.wrapping_sub(1), k + r), (j, r)].into_iter().enumerate()
                {
                    if i >= m {
                        continue;
                    }
                    let power = scaled[i].powi(r as i32);
                    match given {
                        // End knots use the identity frame, so the component is the axis.
                        Some(value) => {
                            fixed[i * n1 + local][component] = scaling.derivative(value, r) * power
                        }
                        None => {
                            entries[side] = Some(Entry {
                                segment: i,
                                local,
                                factor: power,
                            });
                        }
                    }
                }
                if given.is_none() {
                    unknowns.push(Unknown {
                        frame: frames.knot[j],
                        component,
                        entries,
                    });
                }
            }
        }
        if j < m {
            for component in 0..3 {
                for q in 0..bubbles {
                    unknowns.push(Unknown {
                        frame: frames.bubble[j],
                        component,
                        entries: [
                            Some(Entry {
                                segment: j,
                                local: 2 * k + q,
                                factor: 1.0,
                            }),
                            None,
                        ],
                    });
                }
            }
        }
    }
    (fixed, unknowns)
}

/// Jacobi scaling: every unknown is divided by the square root of its Hessian
/// diagonal, which becomes one (directions are unit vectors).
pub(super) fn jacobi_scale(unknowns: &mut [Unknown], q_matrix: &DMatrix<f64>, weight: &[f64]) {
    for unknown in unknowns {
        let diagonal: f64 = unknown
            .entries
            .iter()
            .flatten()
            .map(|e| q_matrix[(e.local, e.local)] * e.factor * e.factor * weight[e.segment])
            .sum();
        if diagonal > 0.0 && diagonal.is_finite() {
            let scale = 1.0 / diagonal.sqrt();
            for e in unknown.entries.iter_mut().flatten() {
                e.factor *= scale;
            }
        }
    }
}

/// The cost `½ yᵀ P y + qᵀ y` of the unknowns (the constant of the fixed data left
/// out): `P` (upper triangle) and `q`, column by column.
pub(super) fn cost_matrix(
    unknowns: &[Unknown],
    frames: &Frames,
    fixed: &[Vector3<f64>],
    q_matrix: &DMatrix<f64>,
    weight: &[f64],
) -> (CscMatrix<f64>, Vec<f64>) {
    let nx = unknowns.len();
    let n1 = q_matrix.nrows();
    // The unknowns of each segment: (unknown, local, factor).
    let mut segment_unknowns: Vec<Vec<(usize, usize, f64)>> = vec![Vec::new(); weight.len()];
    for (v, unknown) in unknowns.iter().enumerate() {
        for e in unknown.entries.iter().flatten() {
            segment_unknowns[e.segment].push((v, e.local, e.factor));
        }
    }
    let mut colptr = Vec::with_capacity(nx + 1);
    let mut rowval = Vec::with_capacity(nx * 16);
    let mut nzval = Vec::with_capacity(nx * 16);
    let mut q = vec![0.0; nx];
    let mut column: Vec<(usize, f64)> = Vec::with_capacity(8 * n1);
    colptr.push(0);
    for (v, unknown) in unknowns.iter().enumerate() {
        column.clear();
        let direction_v = frames.direction(unknown);
        for e in unknown.entries.iter().flatten() {
            let w = weight[e.segment] * e.factor;
            for &(other, local, factor) in &segment_unknowns[e.segment] {
                if other <= v {
                    let d = frames.dot(unknown, &unknowns[other]);
                    if d != 0.0 {
                        column.push((other, q_matrix[(e.local, local)] * w * factor * d));
                    }
                }
            }
            let base = e.segment * n1;
            for local in 0..n1 {
                let z0 = fixed[base + local].dot(&direction_v);
                if z0 != 0.0 {
                    q[v] += q_matrix[(e.local, local)] * w * z0;
                }
            }
        }
        column.sort_unstable_by_key(|(row, _)| *row);
        let mut last = usize::MAX;
        for &(row, value) in &column {
            if row == last {
                if let Some(x) = nzval.last_mut() {
                    *x += value;
                }
            } else {
                rowval.push(row);
                nzval.push(value);
                last = row;
            }
        }
        colptr.push(rowval.len());
    }
    (CscMatrix::new(nx, nx, colptr, rowval, nzval), q)
}

/// The scaled cost of the problem without corridors, `const − qᵀ P⁻¹ q` from a
/// banded factorisation of `P` (`const`, the cost with every unknown zero, if `P`
/// is not numerically positive definite); with corridors (`constrained`), `P`
/// and `q` are then normalised so that this optimum is [`COST_TARGET`]. Also
/// returns the unconstrained optimum's unknowns (`None` if `P` is not numerically
/// positive definite).
// `axis` indexes the entries of `fixed`, not `fixed` (clippy misreads it).
#[allow(clippy::needless_range_loop)]
pub(super) fn normalise(
    p: &mut CscMatrix<f64>,
    q: &mut [f64],
    fixed: &[Vector3<f64>],
    q_matrix: &DMatrix<f64>,
    weight: &[f64],
    constrained: bool,
) -> (f64, Option<Vec<f64>>) {
    let n1 = q_matrix.nrows();
    let mut constant_cost = 0.0;
    for (i, w) in weight.iter().enumerate() {
        for axis in 0..3 {
            let z = nalgebra::DVector::from_fn(n1, |l, _| fixed[i * n1 + l][axis]);
            constant_cost += z.dot(&(q_matrix * &z)) * w;
        }
    }
    let optimum = banded_solve(p, q);
    let unconstrained_cost = match &optimum {
        Some(x) => constant_cost + q.iter().zip(x).map(|(a, b)| a * b).sum::<f64>(),
        None => constant_cost,
    };
    // Normalise the objective so that its optimum is of order ten: the dual variables
    // are then of order one and the interior-point iterations start well centred.
    // (Without corridors Clarabel only solves one linear system; leave it as it is.)
    if constrained {
        let cost_scale = COST_TARGET
            / unconstrained_cost
                .max(constant_cost * 1e-4)
                .max(f64::MIN_POSITIVE);
        p.nzval.iter_mut().for_each(|x| *x *= cost_scale);
        q.iter_mut().for_each(|x| *x *= cost_scale);
    }
    (unconstrained_cost, optimum)
}

/// The corridor rows' evaluation functionals `E` (rows × (n + 1)) on the Hermite
/// data `z`: the offset at the samples `τ_j = j/(n_c + 1)` (4.26) or its interior
/// Bernstein control points.
pub(super) fn corridor_functionals(request: &PlanRequest, m_matrix: &DMatrix<f64>) -> DMatrix<f64> {
    let n = request.degree;
    let n1 = n + 1;
    match request.corridor_mode {
        CorridorMode::Sampled => {
            let nc = request.corridor_samples;
            let powers = DMatrix::from_fn(nc, n1, |j, l| {
                ((j + 1) as f64 / (nc + 1) as f64).powi(l as i32)
            });
            powers * m_matrix
        }
        CorridorMode::Guaranteed => {
            let control = polynomial::power_to_bernstein(n) * m_matrix;
            control.rows(1, n.saturating_sub(1)).into_owned()
        }
    }
}

/// The corridor rows of every constrained segment: their geometry and right-hand
/// sides, the lifted offsets' equalities first.
pub(super) struct CorridorRowSet {
    /// Per segment, its rows (`None` without a corridor).
    pub(super) segments: Vec<Option<CorridorRows>>,
    /// `b`.
    pub(super) b: Vec<f64>,
    /// Per row: (segment, metres per unit of the row, corridor width in metres).
    pub(super) meta: Vec<(usize, f64, f64)>,
    /// The first `equalities` rows are equalities.
    pub(super) equalities: usize,
    /// Lifted offset unknowns `ξ'`, two per corridor point.
    pub(super) lifted: usize,
}

impl CorridorRowSet {
    pub(super) fn new(
        request: &PlanRequest,
        segments: &Segments,
        frames: &Frames,
        scaling: &Scaling,
        fixed: &[Vector3<f64>],
        functionals: &DMatrix<f64>,
        lifted: bool,
    ) -> Self {
        let n1 = request.degree + 1;
        let widths = &segments.widths;
        let ne = functionals.nrows();
        let mut rows: Vec<Option<CorridorRows>> = vec![None; segments.direction.len()];
        let mut b_eq = Vec::new();
        let mut b_ineq = Vec::new();
        let mut eq_meta: Vec<(usize, f64, f64)> = Vec::new();
        let mut ineq_meta: Vec<(usize, f64, f64)> = Vec::new();
        let mut lifted_count = 0;
        for &i in &segments.constrained {
            let Some(u) = segments.direction[i] else {
                continue;
            };
            let projection = Matrix3::identity() - u * u.transpose();
            let mut e = frames.basis[i];
            for v in &mut e {
                for x in v.iter_mut() {
                    if x.abs() < DOT_EPS {
                        *x = 0.0;
                    }
                }
            }
            let implied = implied_axis(&u);
            let axes: Vec<usize> = (0..3)
                .filter(|a| {
                    if implied == Some(*a) {
                        false
                    } else if lifted {
                        e.iter().any(|v| v[*a] != 0.0)
                    } else {
                        projection.row(*a).iter().any(|x| *x != 0.0)
                    }
                })
                .collect();
            let delta = widths[i] / scaling.length;
            let origin = scaling.position(&request.waypoints[i]);
            let first_eq = b_eq.len();
            let first_ineq = b_ineq.len();
            for row in 0..ne {
                // The fixed part of p(τ_row) − W̃ᵢ.
                let value: Vector3<f64> = (0..n1).fold(Vector3::zeros(), |acc, l| {
                    acc + fixed[i * n1 + l] * functionals[(row, l)]
                }) - origin;
                if lifted {
                    // G y − δ̃ ξ' = −e_cᵀ (fixed part): ξ' = e_cᵀ (p − W̃ᵢ) / δ̃; |(ξ'₁ e₁ + ξ'₂ e₂)_a| ≤ 1.
                    for v in &e {
                        b_eq.push(-v.dot(&value));
                        eq_meta.push((i, scaling.length, widths[i]));
                    }
                    for _ in &axes {
                        b_ineq.push(1.0);
                        b_ineq.push(1.0);
                        ineq_meta.push((i, widths[i], widths[i]));
                        ineq_meta.push((i, widths[i], widths[i]));
                    }
                } else {
                    // d_a = G y + (I − u uᵀ)_a (fixed part).
                    for &a in &axes {
                        let offset = projection.row(a).dot(&value.transpose());
                        b_ineq.push(delta - offset);
                        b_ineq.push(delta + offset);
                        ineq_meta.push((i, scaling.length, widths[i]));
                        ineq_meta.push((i, scaling.length, widths[i]));
                    }
                }
            }
            rows[i] = Some(CorridorRows {
                delta,
                first_eq,
                first_ineq,
                projection,
                basis: e,
                axes,
            });
            if lifted {
                lifted_count += 2 * ne;
            }
        }
        let equalities = b_eq.len();
        let mut b = b_eq;
        b.extend_from_slice(&b_ineq);
        let mut meta = eq_meta;
        meta.extend_from_slice(&ineq_meta);
        Self {
            segments: rows,
            b,
            meta,
            equalities,
            lifted: lifted_count,
        }
    }
}

/// `A`, column by column: each trajectory unknown's entries in the rows of segment
/// `j − 1`, then of segment `j`; then the lifted offsets' columns.
pub(super) fn constraint_matrix(
    unknowns: &[Unknown],
    frames: &Frames,
    rows: &CorridorRowSet,
    functionals: &DMatrix<f64>,
    lifted: bool,
) -> CscMatrix<f64> {
    let nx = unknowns.len();
    let ne = functionals.nrows();
    let n_eq = rows.equalities;
    let nvar = nx + rows.lifted;
    let per_entry = if lifted { 2 * ne } else { 6 * ne };
    let capacity = 2 * nx * per_entry + rows.lifted * 7;
    let mut colptr = Vec::with_capacity(nvar + 1);
    let mut rowval = Vec::with_capacity(capacity);
    let mut nzval = Vec::with_capacity(capacity);
    colptr.push(0);
    for unknown in unknowns {
        let direction_v = frames.direction(unknown);
        for e in unknown.entries.iter().flatten() {
            let Some(seg) = &rows.segments[e.segment] else {
                continue;
            };
            // Coefficients of this unknown in the offset coordinates (lifted) or in the
            // offset components (direct).
            let mut weights = [(0usize, 0.0f64); 3];
            let mut count = 0;
            if lifted {
                for (c, v) in seg.basis.iter().enumerate() {
                    let d = v.dot(&direction_v);
                    if d.abs() >= DOT_EPS {
                        weights[count] = (c, d);
                        count += 1;
                    }
                }
            } else {
                for (ia, &a) in seg.axes.iter().enumerate() {
                    let d = seg.projection.row(a).dot(&direction_v.transpose());
                    if d != 0.0 {
                        weights[count] = (ia, d);
                        count += 1;
                    }
                }
            }
            let weights = &weights[..count];
            let na = seg.axes.len();
            for row in 0..ne {
                let g = functionals[(row, e.local)] * e.factor;
                if g == 0.0 {
                    continue;
                }
                for &(c, d) in weights {
                    if lifted {
                        rowval.push(seg.first_eq + 2 * row + c);
                        nzval.push(g * d);
                    } else {
                        let r = n_eq + seg.first_ineq + 2 * (row * na + c);
                        rowval.push(r);
                        nzval.push(g * d);
                        rowval.push(r + 1);
                        nzval.push(-g * d);
                    }
                }
            }
        }
        colptr.push(rowval.len());
    }
    if lifted {
        // ξ' columns: −δ̃ in their definition row, d/δ̃ = ξ'₁ e₁ + ξ'₂ e₂ in the bounds.
        for seg in rows.segments.iter().flatten() {
            let na = seg.axes.len();
            for row in 0..ne {
                for (c, v) in seg.basis.iter().enumerate() {
                    rowval.push(seg.first_eq + 2 * row + c);
                    nzval.push(-seg.delta);
                    for (ia, &a) in seg.axes.iter().enumerate() {
                        if v[a] != 0.0 {
                            let r = n_eq + seg.first_ineq + 2 * (row * na + ia);
                            rowval.push(r);
                            nzval.push(v[a]);
                            rowval.push(r + 1);
                            nzval.push(-v[a]);
                        }
                    }
                    colptr.push(rowval.len());
                }
            }
        }
    }
    CscMatrix::new(rows.b.len(), nvar, colptr, rowval, nzval)
}

/// The optimum of the normalised objective `½ yᵀ P y + qᵀ y` is brought to about this.
pub(super) const COST_TARGET: f64 = 10.0;

/// Solves `P x = −q` for the symmetric positive definite `P` given by its upper
/// triangle, by a Cholesky factorisation in band storage (`P` is block-tridiagonal in
/// the knot-by-knot ordering). `None` if `P` is not numerically positive definite.
pub(super) fn banded_solve(p: &CscMatrix<f64>, q: &[f64]) -> Option<Vec<f64>> {
    let n = p.n;
    if n == 0 {
        return Some(Vec::new());
    }
    // Half bandwidth.
    let mut b = 0;
    for j in 0..n {
        if let Some(first) = p.rowval.get(p.colptr[j]) {
            b = b.max(j.saturating_sub(*first));
        }
    }
    let w = b + 1;
    // band[j * w + d] = P[j − d, j] (column j, d above the diagonal); then the Cholesky
    // factor Rᵀ R with the same layout.
    let mut band = vec![0.0; n * w];
    for j in 0..n {
        for idx in p.colptr[j]..p.colptr[j + 1] {
            let i = p.rowval[idx];
            if i <= j {
                band[j * w + (j - i)] += p.nzval[idx];
            }
        }
    }
    let scale = (0..n).map(|j| band[j * w]).fold(0.0, f64::max);
    for j in 0..n {
        let lo = j.saturating_sub(b);
        for i in lo..=j {
            // R[i, j] = (P[i, j] − Σ_{k<i} R[k, i] R[k, j]) / R[i, i]
            let mut sum = band[j * w + (j - i)];
            let klo = lo.max(i.saturating_sub(b));
            // Σ_{k = klo..i} R[k, i] R[k, j], both stored contiguously (k descending).
            let column_i = &band[i * w + 1..=i * w + (i - klo)];
            let column_j = &band[j * w + (j - i) + 1..=j * w + (j - klo)];
            sum -= column_i
                .iter()
                .zip(column_j)
                .map(|(a, b)| a * b)
                .sum::<f64>();
            if i == j {
                if sum.is_nan() || sum <= 1e-13 * scale {
                    return None;
                }
                band[j * w] = sum.sqrt();
            } else {
                band[j * w + (j - i)] = sum / band[i * w];
            }
        }
    }
    // Rᵀ y = −q, then R x = y.
    let mut x: Vec<f64> = q.iter().map(|v| -v).collect();
    for j in 0..n {
        let lo = j.saturating_sub(b);
        let mut sum = x[j];
        for k in lo..j {
            sum -= band[j * w + (j - k)] * x[k];
        }
        x[j] = sum / band[j * w];
    }
    for j in (0..n).rev() {
        let hi = (j + b).min(n - 1);
        let mut sum = x[j];
        for k in (j + 1)..=hi {
            sum -= band[k * w + (k - j)] * x[k];
        }
        x[j] = sum / band[j * w];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// An orthonormal basis of the plane perpendicular to the unit vector `u`; the first
/// vector has an exact zero in the component where `|u|` is smallest.
pub(super) fn perpendicular_basis(u: &Vector3<f64>) -> [Vector3<f64>; 2] {
    let smallest = (0..3).fold(
        0,
        |best, a| if u[a].abs() < u[best].abs() { a } else { best },
    );
    let mut axis = Vector3::zeros();
    axis[smallest] = 1.0;
    let mut first = u.cross(&axis);
    first /= first.norm();
    first[smallest] = 0.0;
    let second = u.cross(&first);
    let second = second / second.norm();
    [first, second]
}

/// The component of the offset `d ⊥ u` whose bounds the other two imply, if any:
/// `u_a d_a = −Σ_{b≠a} u_b d_b` gives `|d_a| ≤ δ Σ_{b≠a} |u_b| / |u_a| ≤ δ` once
/// `|d_b| ≤ δ` for `b ≠ a`, whenever `|u_a| ≥ Σ_{b≠a} |u_b|` (only the largest
/// `|u_a|` can qualify, and only one component is dropped). The cross-section of the
/// corridor is then a parallelogram, bounded by four rows instead of six.
pub(super) fn implied_axis(u: &Vector3<f64>) -> Option<usize> {
    let largest = u.iamax();
    (2.0 * u[largest].abs() >= u.abs().sum()).then_some(largest)
}

/// Zeroes entries that are round-off of structural zeros (relative to the row).
pub(super) fn drop_round_off(mut e: DMatrix<f64>) -> DMatrix<f64> {
    for mut row in e.row_iter_mut() {
        let scale = row.amax();
        for x in row.iter_mut() {
            if x.abs() <= 1e-13 * scale {
                *x = 0.0;
            }
        }
    }
    e
}
