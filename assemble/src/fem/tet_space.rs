//! Taylor-Hood P2-P1 on a tetrahedral mesh (the second layer of the 3-D
//! assembly): the mesh as vertices and positively oriented tetrahedra, a
//! structured box mesh for tests, the P2 node numbering (vertices, then one
//! node per edge), and the Stokes blocks — the viscous operator `ν ∫ ∇u : ∇v`
//! on the 3 components of the P2 velocity, the mass, and the divergence
//! `∫ q div u` against P1 — assembled with [`crate::tetrahedra::tet14`], which
//! integrates them exactly.

use crate::assembly::Triplets;
use crate::tetrahedra::{p2_grads, p2_values, tet14, TetGeometry, EDGES};
use std::collections::HashMap;

/// Vertices and tetrahedra (each positively oriented: `det [p1-p0, p2-p0,
/// p3-p0] > 0`).
#[derive(Clone, Debug)]
pub struct TetMesh {
    pub vertices: Vec<[f64; 3]>,
    pub tets: Vec<[usize; 4]>,
}

impl TetMesh {
    /// The box `[0, lx] x [0, ly] x [0, lz]` with `n[0] x n[1] x n[2]` cubes,
    /// each cut into the six tetrahedra around its main diagonal (Kuhn's
    /// subdivision: conforming across cubes).
    pub fn cuboid(n: [usize; 3], len: [f64; 3]) -> TetMesh {
        let id = |i: usize, j: usize, k: usize| (k * (n[1] + 1) + j) * (n[0] + 1) + i;
        let mut vertices = Vec::new();
        for k in 0..=n[2] {
            for j in 0..=n[1] {
                for i in 0..=n[0] {
                    vertices.push([
                        len[0] * i as f64 / n[0] as f64,
                        len[1] * j as f64 / n[1] as f64,
                        len[2] * k as f64 / n[2] as f64,
                    ]);
                }
            }
        }
        let mut tets = Vec::new();
        // the six paths from corner 000 to 111, one axis at a time
        let perms = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    for p in perms {
                        let mut c = [i, j, k];
                        let mut t = [id(c[0], c[1], c[2]); 4];
                        for (s, &axis) in p.iter().enumerate() {
                            c[axis] += 1;
                            t[s + 1] = id(c[0], c[1], c[2]);
                        }
                        tets.push(t);
                    }
                }
            }
        }
        let mut m = TetMesh { vertices, tets };
        m.orient();
        m
    }

    /// Turn every negatively oriented tetrahedron.
    pub fn orient(&mut self) {
        for t in &mut self.tets {
            let p = t.map(|v| self.vertices[v]);
            let e = |k: usize| [p[k][0] - p[0][0], p[k][1] - p[0][1], p[k][2] - p[0][2]];
            let (a, b, c) = (e(1), e(2), e(3));
            let det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]);
            if det < 0.0 {
                t.swap(2, 3);
            }
        }
    }
}

/// The P2 nodes of a tetrahedral mesh: the vertices (`0..nvert`), then one
/// node per edge; per tetrahedron its ten nodes in the order of
/// [`crate::tetrahedra::EDGES`].
#[derive(Clone, Debug)]
pub struct TetSpace {
    pub mesh: TetMesh,
    /// Coordinates of every P2 node.
    pub nodes: Vec<[f64; 3]>,
    /// The ten nodes of each tetrahedron.
    pub p2: Vec<[usize; 10]>,
    /// The node of each edge `(a, b)`, `a < b`.
    pub edge_nodes: HashMap<(usize, usize), usize>,
}

impl TetSpace {
    pub fn new(mesh: TetMesh) -> TetSpace {
        let mut nodes = mesh.vertices.clone();
        let mut edge: HashMap<(usize, usize), usize> = HashMap::new();
        let mut p2 = Vec::with_capacity(mesh.tets.len());
        for t in &mesh.tets {
            let mut n10 = [0usize; 10];
            n10[..4].copy_from_slice(t);
            for (e, &(i, j)) in EDGES.iter().enumerate() {
                let (a, b) = (t[i].min(t[j]), t[i].max(t[j]));
                let next = nodes.len();
                let id = *edge.entry((a, b)).or_insert(next);
                if id == next {
                    let (pa, pb) = (mesh.vertices[a], mesh.vertices[b]);
                    nodes.push([0, 1, 2].map(|d| 0.5 * (pa[d] + pb[d])));
                }
                n10[4 + e] = id;
            }
            p2.push(n10);
        }
        TetSpace {
            mesh,
            nodes,
            p2,
            edge_nodes: edge,
        }
    }

    /// The P2 node of the edge between vertices `a` and `b`.
    pub fn edge_node(&self, a: usize, b: usize) -> Option<usize> {
        self.edge_nodes.get(&(a.min(b), a.max(b))).copied()
    }

    /// P1 unknowns (the vertices).
    pub fn nvert(&self) -> usize {
        self.mesh.vertices.len()
    }

    /// P2 nodes.
    pub fn nnodes(&self) -> usize {
        self.nodes.len()
    }

    /// The geometry of tetrahedron `t`.
    pub fn geometry(&self, t: usize) -> TetGeometry {
        TetGeometry::new(self.mesh.tets[t].map(|v| self.mesh.vertices[v]))
            .expect("a degenerate tetrahedron")
    }
}

/// The Stokes blocks on all unknowns (velocity component `d` of node `i`
/// is unknown `3 i + d`): `ν ∫ ∇u : ∇v` (`3 nnodes` square), the velocity
/// mass, and `∫ q div u` (`nvert x 3 nnodes`, the transpose of `-G`).
pub fn stokes_blocks(space: &TetSpace, nu: f64) -> (Triplets, Triplets, Triplets) {
    let rule = tet14();
    let nt = space.mesh.tets.len();
    let (mut k, mut m, mut d) = (
        Triplets::with_capacity(nt * 300),
        Triplets::with_capacity(nt * 300),
        Triplets::with_capacity(nt * 120),
    );
    for t in 0..nt {
        let geo = space.geometry(t);
        let n10 = space.p2[t];
        let v4 = space.mesh.tets[t];
        let mut ke = [[0.0; 10]; 10];
        let mut me = [[0.0; 10]; 10];
        let mut de = [[[0.0; 3]; 10]; 4]; // de[k][j][c] = ∫ ψ_k ∂_c φ_j
        for (l, w) in rule.points.iter().zip(&rule.weights) {
            let wv = w * geo.volume;
            let (phi, dphi) = (p2_values(*l), p2_grads(*l, &geo.grad));
            for i in 0..10 {
                for j in 0..10 {
                    let g: f64 = (0..3).map(|c| dphi[i][c] * dphi[j][c]).sum();
                    ke[i][j] += wv * nu * g;
                    me[i][j] += wv * phi[i] * phi[j];
                }
            }
            for q in 0..4 {
                for j in 0..10 {
                    for c in 0..3 {
                        de[q][j][c] += wv * l[q] * dphi[j][c];
                    }
                }
            }
        }
        for i in 0..10 {
            for j in 0..10 {
                for c in 0..3 {
                    k.push(3 * n10[i] + c, 3 * n10[j] + c, ke[i][j]);
                    m.push(3 * n10[i] + c, 3 * n10[j] + c, me[i][j]);
                }
            }
        }
        for q in 0..4 {
            for j in 0..10 {
                for c in 0..3 {
                    d.push(v4[q], 3 * n10[j] + c, de[q][j][c]);
                }
            }
        }
    }
    (k, m, d)
}

/// The convective term of the Navier-Stokes residual, `∫ (u·∇)u · v` for
/// every velocity unknown, and its Jacobian at `u`, `∫ ((w·∇)u + (u·∇)w) ·
/// v` (the linearization of the seed paper's eq. 2.10 around `w = u`), with
/// the 14-point rule (exact: degree 5). `u`: 3 values per P2 node.
pub fn convection(space: &TetSpace, u: &[f64]) -> (Vec<f64>, Triplets) {
    convection_parts(space, u, true)
}

/// The convective residual `∫ (u·∇)u · v` alone (for line searches).
pub fn convection_residual(space: &TetSpace, u: &[f64]) -> Vec<f64> {
    convection_parts(space, u, false).0
}

fn convection_parts(space: &TetSpace, u: &[f64], want_jac: bool) -> (Vec<f64>, Triplets) {
    let rule = tet14();
    let nt = space.mesh.tets.len();
    let mut r = vec![0.0; 3 * space.nnodes()];
    let mut jac = Triplets::with_capacity(if want_jac { nt * 900 } else { 0 });
    for t in 0..nt {
        let geo = space.geometry(t);
        let n10 = space.p2[t];
        let mut je = [[[[0.0; 10]; 10]; 3]; 3]; // je[d][c][i][j]
        for (l, w) in rule.points.iter().zip(&rule.weights) {
            let wv = w * geo.volume;
            let (phi, dphi) = (p2_values(*l), p2_grads(*l, &geo.grad));
            let mut uu = [0.0; 3];
            let mut gu = [[0.0; 3]; 3]; // gu[d][c] = ∂_c u_d
            for j in 0..10 {
                for d in 0..3 {
                    let ud = u[3 * n10[j] + d];
                    uu[d] += ud * phi[j];
                    for c in 0..3 {
                        gu[d][c] += ud * dphi[j][c];
                    }
                }
            }
            for i in 0..10 {
                for d in 0..3 {
                    let conv: f64 = (0..3).map(|c| uu[c] * gu[d][c]).sum();
                    r[3 * n10[i] + d] += wv * conv * phi[i];
                }
                if !want_jac {
                    continue;
                }
                for j in 0..10 {
                    let adv: f64 = (0..3).map(|c| uu[c] * dphi[j][c]).sum();
                    for d in 0..3 {
                        je[d][d][i][j] += wv * adv * phi[i];
                        for c in 0..3 {
                            je[d][c][i][j] += wv * phi[j] * gu[d][c] * phi[i];
                        }
                    }
                }
            }
        }
        if !want_jac {
            continue;
        }
        for d in 0..3 {
            for c in 0..3 {
                for i in 0..10 {
                    for j in 0..10 {
                        jac.push(3 * n10[i] + d, 3 * n10[j] + c, je[d][c][i][j]);
                    }
                }
            }
        }
    }
    (r, jac)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flowlqr::factor::ShiftedPattern;
    use flowlqr::sparse::Csc;

    #[test]
    fn the_box_mesh_is_conforming_and_fills_the_box() {
        let m = TetMesh::cuboid([2, 3, 2], [1.0, 1.5, 0.5]);
        assert_eq!(m.tets.len(), 6 * 12);
        let s = TetSpace::new(m);
        let vol: f64 = (0..s.mesh.tets.len()).map(|t| s.geometry(t).volume).sum();
        assert!((vol - 0.75).abs() < 1e-14);
        // conforming: every interior face is shared by exactly two tetrahedra
        let mut faces: HashMap<[usize; 3], usize> = HashMap::new();
        for t in &s.mesh.tets {
            for skip in 0..4 {
                let mut f: Vec<usize> = (0..4).filter(|&k| k != skip).map(|k| t[k]).collect();
                f.sort_unstable();
                *faces.entry([f[0], f[1], f[2]]).or_default() += 1;
            }
        }
        assert!(faces.values().all(|&c| c == 1 || c == 2));
        // the boundary faces tile the box's surface: 2 triangles per square
        let boundary = faces.values().filter(|&&c| c == 1).count();
        assert_eq!(boundary, 2 * 2 * (2 * 3 + 3 * 2 + 2 * 2));
        // P2 nodes: vertices + edges (Euler: V - E + F - T = 1)
        let (v, t) = (s.nvert(), s.mesh.tets.len());
        let e = s.nnodes() - v;
        assert_eq!(v as i64 - e as i64 + faces.len() as i64 - t as i64, 1);
    }

    /// A quadratic Stokes flow, `u = (y (1 - y), 0, 0)`, `p = -2 ν x`
    /// (`-ν Δu + ∇p = 0`, `div u = 0`), lies in P2-P1: with its values on the
    /// boundary nodes and the pressure fixed at one vertex, the discrete
    /// solution is exact to rounding. A wrong sign, a missing component or a
    /// mis-numbered edge node shows at once.
    /// The convective Jacobian against central differences of the residual
    /// at a smooth non-polynomial field, and exactly: at the constant wind
    /// `w = (a, 0, 0)`, applied to `v = (x, 0, 0)`, it is `∫ ((w·∇)v +
    /// (v·∇)w)·φ_i = a ∫ φ_i` on the x-unknowns: `a` times the row sums of the
    /// mass.
    #[test]
    fn convection_jacobian_matches_differences_and_exact_integrals() {
        let s = TetSpace::new(TetMesh::cuboid([2, 2, 1], [1.0, 0.8, 0.5]));
        let n = 3 * s.nnodes();
        let field = |x: [f64; 3]| [(x[1] * 2.0).sin(), x[0] * x[2], (x[0] + x[1]).cos()];
        let u: Vec<f64> = (0..n).map(|i| field(s.nodes[i / 3])[i % 3]).collect();
        let (r0, jac) = convection(&s, &u);
        let jc = jac.csc(n, n);
        let dir: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 / 11.0 - 0.5).collect();
        let h = 1e-6;
        let shifted = |sign: f64| -> Vec<f64> {
            let v: Vec<f64> = u.iter().zip(&dir).map(|(a, b)| a + sign * h * b).collect();
            convection(&s, &v).0
        };
        let (rp, rm) = (shifted(1.0), shifted(-1.0));
        let dmat = faer::Mat::from_fn(n, 1, |i, _| dir[i]);
        let jd = jc.mul(false, dmat.as_ref());
        let mut worst: f64 = 0.0;
        let scale = r0.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            worst = worst.max((fd - jd[(i, 0)]).abs());
        }
        assert!(
            worst < 1e-7 * scale.max(1.0),
            "Jacobian vs differences: {worst:e}"
        );
        // exact: the Jacobian at w = (a, 0, 0) applied to v = (x, 0, 0)
        let a = 1.7;
        let w: Vec<f64> = (0..n).map(|i| if i % 3 == 0 { a } else { 0.0 }).collect();
        let (_, jw) = convection(&s, &w);
        let v = faer::Mat::from_fn(
            n,
            1,
            |i, _| if i % 3 == 0 { s.nodes[i / 3][0] } else { 0.0 },
        );
        let got = jw.csc(n, n).mul(false, v.as_ref());
        let (_, mass, _) = stokes_blocks(&s, 1.0);
        let ones = faer::Mat::from_fn(n, 1, |i, _| if i % 3 == 0 { 1.0 } else { 0.0 });
        let want = mass.csc(n, n).mul(false, ones.as_ref());
        for i in 0..n {
            assert!((got[(i, 0)] - a * want[(i, 0)]).abs() < 1e-13, "row {i}");
        }
    }

    #[test]
    fn stokes_reproduces_a_quadratic_flow_to_rounding() {
        assert!(quadratic_flow_error(0.7, 0.7) < 1e-10);
        // the blocks assembled with another viscosity than the flow's: far off
        assert!(quadratic_flow_error(0.7, 0.9) > 1e-3);
    }

    /// The largest nodal error of the discrete Stokes solution for the
    /// quadratic flow of viscosity `nu`, the blocks assembled with `nu_asm`.
    fn quadratic_flow_error(nu: f64, nu_asm: f64) -> f64 {
        let s = TetSpace::new(TetMesh::cuboid([3, 2, 2], [1.5, 1.0, 1.0]));
        let u_ex = |x: [f64; 3]| [x[1] * (1.0 - x[1]), 0.0, 0.0];
        let p_ex = |x: [f64; 3]| -2.0 * nu * x[0];
        let (u, p) = solve_stokes(
            &s,
            nu_asm,
            [1.5, 1.0, 1.0],
            &u_ex,
            &|_| [0.0; 3],
            p_ex(s.mesh.vertices[0]),
        );
        let mut err: f64 = 0.0;
        for (i, x) in s.nodes.iter().enumerate() {
            for c in 0..3 {
                err = err.max((u[3 * i + c] - u_ex(*x)[c]).abs());
            }
        }
        for (v, x) in s.mesh.vertices.iter().enumerate() {
            err = err.max((p[v] - p_ex(*x)).abs());
        }
        err
    }

    /// The discrete Stokes problem `-ν Δu + ∇p = f`, `div u = 0` in the box
    /// `[0, len]`, `u = u_bc` on its boundary nodes, the pressure at vertex 0
    /// fixed to `p0`: the saddle point `[[K, -D^T], [-D, 0]]` with the
    /// Dirichlet rows replaced, solved by the sparse LU. Returns the nodal
    /// velocity (3 per node) and the vertex pressures.
    fn solve_stokes(
        s: &TetSpace,
        nu: f64,
        len: [f64; 3],
        u_bc: &dyn Fn([f64; 3]) -> [f64; 3],
        f: &dyn Fn([f64; 3]) -> [f64; 3],
        p0: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let (k, _m, d) = stokes_blocks(s, nu);
        let (nn, np) = (s.nnodes(), s.nvert());
        let nu_all = 3 * nn;
        let n = nu_all + np;
        let on_boundary =
            |x: [f64; 3]| (0..3).any(|c| x[c].abs() < 1e-12 || (x[c] - len[c]).abs() < 1e-12);
        let fixed: Vec<bool> = (0..nu_all).map(|i| on_boundary(s.nodes[i / 3])).collect();
        let bc = |j: usize| u_bc(s.nodes[j / 3])[j % 3];
        let mut rhs = load(s, f);
        rhs.resize(n, 0.0);
        let mut t = Triplets::with_capacity(k.vals.len() + 2 * d.vals.len());
        for i in 0..nu_all {
            if fixed[i] {
                t.push(i, i, 1.0);
                rhs[i] = bc(i);
            }
        }
        let pin = 0usize;
        for q in 0..k.vals.len() {
            let (i, j, v) = (k.rows[q], k.cols[q], k.vals[q]);
            if fixed[i] {
                continue;
            }
            if fixed[j] {
                rhs[i] -= v * bc(j);
            } else {
                t.push(i, j, v);
            }
        }
        for q in 0..d.vals.len() {
            let (pr, j, v) = (d.rows[q], d.cols[q], d.vals[q]);
            // momentum: ∫ ∇p·v = -∫ p div v, the column of -D^T
            if !fixed[j] {
                if pr == pin {
                    rhs[j] += v * p0;
                } else {
                    t.push(j, nu_all + pr, -v);
                }
            }
            // continuity: -∫ q div u = 0
            if pr != pin {
                if fixed[j] {
                    rhs[nu_all + pr] += v * bc(j);
                } else {
                    t.push(nu_all + pr, j, -v);
                }
            }
        }
        t.push(nu_all + pin, nu_all + pin, 1.0);
        rhs[nu_all + pin] = p0;
        let a: Csc = t.csc(n, n);
        let pat = ShiftedPattern::new("stokes 3-D", n, &[(0, 0, &a)], &[]).unwrap();
        let lu = pat.factor(0.0f64).unwrap();
        let mut x = faer::Mat::<f64>::from_fn(n, 1, |i, _| rhs[i]);
        lu.solve_in_place(false, x.as_mut());
        let u = (0..nu_all).map(|i| x[(i, 0)]).collect();
        let p = (0..np).map(|v| x[(nu_all + v, 0)]).collect();
        (u, p)
    }

    /// `∫ f · φ_i` for every velocity unknown.
    fn load(s: &TetSpace, f: &dyn Fn([f64; 3]) -> [f64; 3]) -> Vec<f64> {
        let rule = tet14();
        let mut b = vec![0.0; 3 * s.nnodes()];
        for t in 0..s.mesh.tets.len() {
            let geo = s.geometry(t);
            for (l, w) in rule.points.iter().zip(&rule.weights) {
                let (phi, fx) = (p2_values(*l), f(geo.point(*l)));
                for i in 0..10 {
                    for c in 0..3 {
                        b[3 * s.p2[t][i] + c] += w * geo.volume * fx[c] * phi[i];
                    }
                }
            }
        }
        b
    }

    /// Errors of a discrete solution: velocity in L2 and H1 (seminorm),
    /// pressure in L2 modulo constants (the pressure of a flow with the
    /// velocity given on the whole boundary is defined up to one), by the
    /// 14-point rule on every tetrahedron.
    fn errors(
        s: &TetSpace,
        u: &[f64],
        p: &[f64],
        u_ex: &dyn Fn([f64; 3]) -> [f64; 3],
        du_ex: &dyn Fn([f64; 3]) -> [[f64; 3]; 3],
        p_ex: &dyn Fn([f64; 3]) -> f64,
    ) -> [f64; 3] {
        let rule = tet14();
        let ph_at = |t: usize, l: &[f64; 4]| -> f64 {
            let v4 = s.mesh.tets[t];
            (0..4).map(|k| p[v4[k]] * l[k]).sum()
        };
        // the mean of p_h - p, removed below
        let (mut mean, mut vol) = (0.0, 0.0);
        for t in 0..s.mesh.tets.len() {
            let geo = s.geometry(t);
            for (l, w) in rule.points.iter().zip(&rule.weights) {
                mean += w * geo.volume * (ph_at(t, l) - p_ex(geo.point(*l)));
                vol += w * geo.volume;
            }
        }
        let mean = mean / vol;
        let mut e = [0.0; 3];
        for t in 0..s.mesh.tets.len() {
            let geo = s.geometry(t);
            let n10 = s.p2[t];
            for (l, w) in rule.points.iter().zip(&rule.weights) {
                let x = geo.point(*l);
                let (phi, dphi) = (p2_values(*l), p2_grads(*l, &geo.grad));
                let wv = w * geo.volume;
                let (ue, due) = (u_ex(x), du_ex(x));
                for c in 0..3 {
                    let uh: f64 = (0..10).map(|i| u[3 * n10[i] + c] * phi[i]).sum();
                    e[0] += wv * (uh - ue[c]).powi(2);
                    for dd in 0..3 {
                        let g: f64 = (0..10).map(|i| u[3 * n10[i] + c] * dphi[i][dd]).sum();
                        e[1] += wv * (g - due[c][dd]).powi(2);
                    }
                }
                e[2] += wv * (ph_at(t, l) - p_ex(x) - mean).powi(2);
            }
        }
        e.map(f64::sqrt)
    }

    /// The manufactured flow `u = curl ψ`, `ψ = (sin πy sin πz, sin πz sin πx,
    /// sin πx sin πy)` (divergence-free, `Δu = -2π² u`), `p = cos πx cos πy
    /// cos πz`, on the unit cube with 4, 8 cubes per side: P2-P1 converges at
    /// its orders, velocity L2 3, H1 2, pressure L2 2 (rates above 2.6, 1.8,
    /// 1.8 between the two meshes).
    #[test]
    fn p2_p1_converges_at_its_orders_on_a_manufactured_3d_flow() {
        use std::f64::consts::PI;
        let nu = 0.5;
        let (sn, cs) = (|t: f64| (PI * t).sin(), |t: f64| (PI * t).cos());
        let u_ex = |x: [f64; 3]| {
            [
                PI * sn(x[0]) * (cs(x[1]) - cs(x[2])),
                PI * sn(x[1]) * (cs(x[2]) - cs(x[0])),
                PI * sn(x[2]) * (cs(x[0]) - cs(x[1])),
            ]
        };
        let du_ex = |x: [f64; 3]| {
            let p2 = PI * PI;
            [
                [
                    p2 * cs(x[0]) * (cs(x[1]) - cs(x[2])),
                    -p2 * sn(x[0]) * sn(x[1]),
                    p2 * sn(x[0]) * sn(x[2]),
                ],
                [
                    p2 * sn(x[1]) * sn(x[0]),
                    p2 * cs(x[1]) * (cs(x[2]) - cs(x[0])),
                    -p2 * sn(x[1]) * sn(x[2]),
                ],
                [
                    -p2 * sn(x[2]) * sn(x[0]),
                    p2 * sn(x[2]) * sn(x[1]),
                    p2 * cs(x[2]) * (cs(x[0]) - cs(x[1])),
                ],
            ]
        };
        let p_ex = |x: [f64; 3]| cs(x[0]) * cs(x[1]) * cs(x[2]);
        let f = |x: [f64; 3]| {
            let u = u_ex(x);
            let gp = [
                -PI * sn(x[0]) * cs(x[1]) * cs(x[2]),
                -PI * cs(x[0]) * sn(x[1]) * cs(x[2]),
                -PI * cs(x[0]) * cs(x[1]) * sn(x[2]),
            ];
            [0, 1, 2].map(|c| 2.0 * nu * PI * PI * u[c] + gp[c])
        };
        let run = |n: usize| {
            let s = TetSpace::new(TetMesh::cuboid([n; 3], [1.0; 3]));
            let (u, p) = solve_stokes(&s, nu, [1.0; 3], &u_ex, &f, p_ex(s.mesh.vertices[0]));
            errors(&s, &u, &p, &u_ex, &du_ex, &p_ex)
        };
        // (the pressure is pre-asymptotic below 4 cubes per side: 0.133,
        // 0.224, 0.109 at 2, 3, 4; then 0.038, 0.017 at 6, 8)
        let (e4, e8) = (run(4), run(8));
        let rates = [0, 1, 2].map(|k| (e4[k] / e8[k]).log2());
        eprintln!("3-D P2-P1 errors n = 4: {e4:.3?}, n = 8: {e8:.3?}, rates {rates:.2?}");
        assert!(
            rates[0] > 2.6 && rates[1] > 1.8 && rates[2] > 1.8,
            "{rates:?}"
        );
        // resolved at n = 8 (a wrong term would not be)
        assert!(e8[0] < 0.01 && e8[1] < 0.5 && e8[2] < 0.05, "{e8:?}");
    }
}
