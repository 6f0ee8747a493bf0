//! The full time-dependent problem, nonlinear: the Navier-Stokes equations
//! and the transport of the species with the discretization of the bundle
//! (P2-P1 / P1 on its mesh, the same boundary conditions), started from the
//! steady state plus a perturbation, with the boundary control
//! `u(t) = -K (x(t) - x_w)` acting through the Robin condition that defines
//! `Bz` (seed paper, Sect. 2: the feedback of the linearization applied to
//! the nonlinear flow).
//!
//! Scheme: BDF2 (BDF1 for the first step), fully implicit in the flow:
//!
//! ```text
//!   M (3 u^{k+1} - 4 u^k + u^{k-1}) / (2h) + R(u^{k+1}, p^{k+1}; g^{k+1}) = 0,
//! ```
//!
//! `R` the steady residual (viscous, convective, pressure, Robin terms), by
//! Newton's method from the extrapolation `2 u^k - u^{k-1}` (one or two
//! iterations: one factorization of the Navier-Stokes Jacobian each); then
//! the concentration by BDF2 with the new velocity (one small linear solve).
//! The control of step `k+1` is the feedback of the new state, implicit:
//! `u^{k+1} = -K_z (z^{k+1} - z_w) - K_c (c~ - c_w)` with the velocity part
//! inside Newton (a rank-`m` term of its Jacobian, `J - F K_z` with
//! `F = ∂R/∂u`, solved by the Woodbury formula with the factorization of `J`
//! the step has anyway: `m` more right-hand sides) and the concentration part
//! at the extrapolation `c~ = 2 c^k - c^{k-1}` (the species follows the flow
//! within the step). A feedback of the extrapolated state alone would be an
//! explicit term whose stiffness grows with the gain, so that a strong `K`
//! (a RADI gain with shifts far left) would limit the time step; with the
//! velocity part implicit the closed loop keeps the time steps of the open
//! loop. A-stable, second order, stable for long runs.

use crate::assembly::{
    concentration_operators, flow_residual, gradient, velocity_mass, volume_residual, FlowData,
    Triplets,
};
use crate::dofs::FreeUnknowns;
use crate::linearization::{flux, Assembled, ReactorData};
use crate::mesh::{Boundary, Tag};
use crate::steady::{free_norm, mul, newton_matrix};
use faer::linalg::solvers::Solve;
use faer::Mat;
use flowlqr::sparse::Csc;
use flowlqr::{Error, Result};

/// Time grid and what to record.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TransientOptions {
    pub t_end: f64,
    pub dt: f64,
    /// Newton iterations per step at most (each a factorization).
    pub max_newton: usize,
    /// Stop Newton when the residual of the step is below this (absolute,
    /// free velocity and pressure rows).
    pub newton_tol: f64,
}

/// One recorded time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Sample {
    pub t: f64,
    /// `(x - x_w)^T M (x - x_w)`, velocity and concentration.
    pub energy: f64,
    pub drag: f64,
    pub lift: f64,
    /// The output functional (flux of the species through Γ_r).
    pub q: f64,
    /// The controls applied.
    pub u: Vec<f64>,
    /// Newton iterations of the step.
    pub newton: usize,
    /// `|xk|` of a dynamic controller's state (none without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub xk_norm: Option<f64>,
}

/// A dynamic output-feedback controller `xk' = ak xk + bk y`, `u = ck xk`
/// reading `y = C (x - x_w)` (`ct`: the bundle's `C^T`, n x p), as `solve
/// controller` writes it. Its state follows the flow's scheme (BDF2, BDF1 at
/// the first step) and is eliminated from each step: with `S = (α/h) I - ak`
/// (`α` = 1.5, or 1 for BDF1) and the history `xh` (`(2 xk^k - xk^(k-1)/2) /
/// h`, or `xk^k / h`), `xk^(k+1) = S^-1 (xh + bk y^(k+1))`, so the control
/// of the new level is `u = ck S^-1 xh - K_e (x - x_w)` with `K_e = -ck S^-1
/// bk C`: an affine feedback of the new state, implicit in Newton as `--k`
/// is (module docs), so plant and controller are one BDF2 step and the
/// closed loop keeps the time steps of the open loop.
#[derive(Clone, Debug)]
pub struct DynamicController {
    pub ak: Mat<f64>,
    pub bk: Mat<f64>,
    pub ck: Mat<f64>,
    pub ct: Mat<f64>,
}

/// The control law of a run.
#[derive(Clone, Copy, Debug)]
pub enum Law<'a> {
    /// No control.
    Open,
    /// `u = -K (x - x_w)`.
    Static(&'a Mat<f64>),
    /// A dynamic controller reading the outputs.
    Dynamic(&'a DynamicController),
}

impl DynamicController {
    /// `(K_e, offset, S^-1)` of a step (see the type's docs).
    fn step_law(
        &self,
        alpha: f64,
        h: f64,
        xh: &Mat<f64>,
    ) -> Result<(Mat<f64>, Vec<f64>, Mat<f64>)> {
        let r = self.ak.nrows();
        let s = Mat::<f64>::identity(r, r) * faer::Scale(alpha / h) - &self.ak;
        let sinv = s.partial_piv_lu().solve(Mat::<f64>::identity(r, r));
        if sinv.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
            return Err(Error::Numerical(
                "the controller's step matrix (α/h) I - Ak is singular: change --dt".into(),
            ));
        }
        let ke = -(&self.ck * (&sinv * &self.bk)) * self.ct.transpose();
        let off = &self.ck * (&sinv * xh);
        Ok((ke, (0..off.nrows()).map(|i| off[(i, 0)]).collect(), sinv))
    }
}

/// The state of the flow at one time (full vectors: fixed values included).
#[derive(Clone, Debug)]
pub struct State {
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub c: Vec<f64>,
}

/// What the time stepper needs of a discretized flow, on triangles or on
/// tetrahedra (full vectors: `dim` velocity components per P2 node, fixed
/// values included; P1 pressure and concentration on the vertices): the
/// residual with the Robin data of given controls, the volume terms for the
/// forces, the transport operators, the flux output, the numbering.
pub trait FlowModel {
    /// The free velocity unknowns and the pressure count (the space's).
    fn unknowns(&self) -> &dyn FreeUnknowns;
    /// Velocity components per node (2 or 3).
    fn dim(&self) -> usize;
    /// The steady state.
    fn steady(&self) -> State;
    fn conc_free(&self) -> &[usize];
    fn conc_free_list(&self) -> &[usize];
    /// The bundle's `Mz`, `Mc` (free unknowns) and its number of inputs.
    fn mz(&self) -> &Csc;
    fn mc(&self) -> &Csc;
    fn inputs(&self) -> usize;
    /// The velocity mass and `G` on all unknowns.
    fn velocity_mass(&self) -> Triplets;
    fn gradient(&self) -> Triplets;
    /// `R_u`, `R_p` at (u, p) with the controls `ctrl` in the Robin data,
    /// and `∂R_u/∂u` if asked.
    fn residual(
        &self,
        u: &[f64],
        p: &[f64],
        ctrl: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>);
    /// The volume terms of `R_u` (no Robin terms): minus it, tested with
    /// the body's nodes, is the force on the body.
    fn volume_residual(&self, u: &[f64], p: &[f64]) -> Vec<f64>;
    /// The P1 mass and transport operator with the wind `u`.
    fn concentration_operators(&self, u: &[f64]) -> (Triplets, Triplets);
    /// The P2 nodes of the body (Γ_r, control patches on it included).
    fn body(&self) -> Vec<usize>;
    /// The output functional (flux of the species through Γ_r).
    fn flux(&self, u: &[f64], c: &[f64]) -> f64;
}

/// The 2-D problem of a bundle assembled on triangles.
pub struct Model2<'a> {
    pub a: &'a Assembled,
    rd: ReactorData,
}

impl<'a> Model2<'a> {
    pub fn new(a: &'a Assembled) -> Model2<'a> {
        Model2 {
            rd: ReactorData::new(&a.space, &a.params),
            a,
        }
    }

    /// Robin data: the steady boundary values plus `Σ ctrl_k g_k` on the
    /// control segments (the profiles of `Bz`).
    fn robin_with<'b>(
        &'b self,
        ctrl: &'b [f64],
    ) -> impl Fn(&Tag, usize, usize, f64, [f64; 2]) -> [f64; 2] + 'b {
        let m = &self.a.space.mesh;
        move |t: &Tag, a: usize, b: usize, s: f64, _x: [f64; 2]| {
            let mut g = self.rd.robin(m, t, a, b, s);
            if let Some(k) = t.control {
                let p = self.rd.controls[k as usize - 1].at(m, a, b, s);
                let v = ctrl.get(k as usize - 1).copied().unwrap_or(0.0);
                g[0] += v * p[0];
                g[1] += v * p[1];
            }
            g
        }
    }

    fn flow_data<'b>(
        &'b self,
        robin: &'b dyn Fn(&Tag, usize, usize, f64, [f64; 2]) -> [f64; 2],
    ) -> FlowData<'b> {
        FlowData {
            nu: self.a.params.nu(),
            eps: self.a.params.penalty,
            convection: true,
            robin,
            force: None,
            traction: None,
        }
    }
}

impl FlowModel for Model2<'_> {
    fn unknowns(&self) -> &dyn FreeUnknowns {
        &self.a.space
    }
    fn dim(&self) -> usize {
        2
    }
    fn steady(&self) -> State {
        State {
            u: self.a.flow.u.clone(),
            p: self.a.flow.p.clone(),
            c: self.a.cw.clone(),
        }
    }
    fn conc_free(&self) -> &[usize] {
        &self.a.space.conc_free
    }
    fn conc_free_list(&self) -> &[usize] {
        &self.a.space.conc_free_list
    }
    fn mz(&self) -> &Csc {
        &self.a.matrices.mz
    }
    fn mc(&self) -> &Csc {
        &self.a.matrices.mc
    }
    fn inputs(&self) -> usize {
        self.a.matrices.bz.ncols()
    }
    fn velocity_mass(&self) -> Triplets {
        velocity_mass(&self.a.space)
    }
    fn gradient(&self) -> Triplets {
        gradient(&self.a.space)
    }
    fn residual(
        &self,
        u: &[f64],
        p: &[f64],
        ctrl: &[f64],
        jacobian: bool,
    ) -> (Vec<f64>, Vec<f64>, Option<Triplets>) {
        let robin = self.robin_with(ctrl);
        let data = self.flow_data(&robin);
        let r = flow_residual(&self.a.space, &data, u, p, jacobian);
        (r.ru, r.rp, r.jac)
    }
    fn volume_residual(&self, u: &[f64], p: &[f64]) -> Vec<f64> {
        let zero = vec![0.0; self.inputs()];
        let robin = self.robin_with(&zero);
        let data = self.flow_data(&robin);
        volume_residual(&self.a.space, &data, u, p).ru
    }
    fn concentration_operators(&self, u: &[f64]) -> (Triplets, Triplets) {
        concentration_operators(&self.a.space, self.a.params.kappa(), u)
    }
    fn body(&self) -> Vec<usize> {
        body_nodes(&self.a.space)
    }
    fn flux(&self, u: &[f64], c: &[f64]) -> f64 {
        flux(&self.a.space, self.a.params.kappa(), u, c)
    }
}

/// The time-dependent problem of a flow model.
pub struct Transient<'a> {
    pub model: &'a dyn FlowModel,
    m_full: Triplets,
    m_csc: Csc,
    g: Triplets,
    /// The P2 nodes of the body (Γ_r), where drag and lift are tested.
    body: Vec<usize>,
    /// Symbolic LUs of the step matrices (the pattern stays, the values change).
    flow_lu: SymbolicCache,
    conc_lu: SymbolicCache,
}

/// A sparse LU whose symbolic part is computed once for a fixed pattern.
#[derive(Default)]
struct SymbolicCache(std::cell::RefCell<Option<flowlqr::factor::ShiftedPattern>>);

impl SymbolicCache {
    /// Solve `a x = b`, reusing the symbolic LU when `a` has the pattern of
    /// the previous call.
    fn solve(&self, name: &str, a: &flowlqr::sparse::Csc, b: &[f64]) -> Result<Vec<f64>> {
        let x = self.solve_many(name, a, Mat::from_fn(b.len(), 1, |i, _| b[i]))?;
        Ok((0..b.len()).map(|i| x[(i, 0)]).collect())
    }

    /// Solve `a X = B` for the columns of `b` with one factorization,
    /// reusing the symbolic LU when `a` has the pattern of the previous call.
    fn solve_many(&self, name: &str, a: &flowlqr::sparse::Csc, b: Mat<f64>) -> Result<Mat<f64>> {
        let mut cell = self.0.borrow_mut();
        let reuse = cell.as_mut().is_some_and(|p| p.set_base(a));
        if !reuse {
            *cell = Some(flowlqr::factor::ShiftedPattern::new(
                name,
                a.nrows,
                &[(0, 0, a)],
                &[],
            )?);
        }
        let pat = cell.as_ref().expect("just set");
        let lu = pat.factor(0.0f64)?;
        let mut x = b;
        lu.solve_in_place(false, x.as_mut());
        if x.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
            return Err(Error::Numerical(format!(
                "{name}: the solve produced non-finite values (singular matrix?)"
            )));
        }
        Ok(x)
    }
}

/// The feedback `u = -K (x - x_w)` of a closed-loop run, in the unknowns of
/// the step's Newton system (free velocity, then pressure).
struct Feedback {
    k: Mat<f64>,
    /// The affine part of the control (a dynamic controller's history).
    offset: Vec<f64>,
    /// `F = ∂R/∂u`: the residual's derivative in the controls, on the
    /// Newton unknowns' rows (the residual is affine in the Robin data).
    f: Mat<f64>,
}

impl Feedback {
    /// The controls at the velocity of `st` and the concentration of `c_at`.
    fn controls(&self, tr: &Transient, st: &State, c_at: &State) -> Vec<f64> {
        let mixed = State {
            u: st.u.clone(),
            p: st.p.clone(),
            c: c_at.c.clone(),
        };
        let x = tr.deviation(&mixed);
        (0..self.k.nrows())
            .map(|i| {
                self.offset.get(i).copied().unwrap_or(0.0)
                    - (0..x.len()).map(|j| self.k[(i, j)] * x[j]).sum::<f64>()
            })
            .collect()
    }

    /// `(J - F K_z)^-1 b` by the Woodbury formula from `J^-1 [b, F]` (one
    /// factorization, `1 + m` columns): with `w = J^-1 b`, `Y = J^-1 F`,
    /// `w + Y (I - K_z Y)^-1 K_z w`.
    fn woodbury(&self, nf: usize, jinv: &Mat<f64>) -> Result<Vec<f64>> {
        let (n, m) = (jinv.nrows(), self.k.nrows());
        let kz = |r: usize, col: usize| -> f64 {
            (0..nf).map(|j| self.k[(r, j)] * jinv[(j, col)]).sum()
        };
        let cap = Mat::from_fn(m, m, |i, j| (if i == j { 1.0 } else { 0.0 }) - kz(i, 1 + j));
        let kw = Mat::from_fn(m, 1, |i, _| kz(i, 0));
        let c = cap.partial_piv_lu().solve(&kw);
        if c.col(0).iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical(
                "time step Newton: the feedback makes the step matrix singular (I - K_z J^-1 F)"
                    .into(),
            ));
        }
        Ok((0..n)
            .map(|i| jinv[(i, 0)] + (0..m).map(|j| jinv[(i, 1 + j)] * c[(j, 0)]).sum::<f64>())
            .collect())
    }
}

/// `u_t` of the new level by the step's formula (BDF2, or BDF1 at the first step).
fn velocity_rate(next: &State, cur: &State, prev: &State, h: f64, bdf2: bool) -> Vec<f64> {
    (0..next.u.len())
        .map(|i| {
            if bdf2 {
                (3.0 * next.u[i] - 4.0 * cur.u[i] + prev.u[i]) / (2.0 * h)
            } else {
                (next.u[i] - cur.u[i]) / h
            }
        })
        .collect()
}

/// The control law of a run as the steps use it: the feedback of the step's
/// Newton (fixed for `--k`, renewed each step for a dynamic controller, see
/// [`DynamicController`]) and the controller's state.
struct Controls<'c> {
    law: Law<'c>,
    fb: Option<Feedback>,
    /// A dynamic controller's state, now and one step back.
    xk: Mat<f64>,
    xk_prev: Mat<f64>,
    /// The step's `S^-1` and history, between `prepare` and `advance`.
    pending: Option<(Mat<f64>, Mat<f64>)>,
}

impl<'c> Controls<'c> {
    fn new(tr: &Transient, law: Law<'c>) -> Self {
        let m = tr.model.inputs();
        let fb = match law {
            Law::Open => None,
            Law::Static(k) => Some(Feedback {
                k: k.clone(),
                offset: Vec::new(),
                f: tr.control_derivative(m),
            }),
            Law::Dynamic(_) => Some(Feedback {
                k: Mat::zeros(m, 0),
                offset: Vec::new(),
                f: tr.control_derivative(m),
            }),
        };
        let r = match law {
            Law::Dynamic(c) => c.ak.nrows(),
            _ => 0,
        };
        Controls {
            law,
            fb,
            xk: Mat::zeros(r, 1),
            xk_prev: Mat::zeros(r, 1),
            pending: None,
        }
    }

    /// The controls at the initial state.
    fn initial(&self, tr: &Transient, x0: &State) -> Vec<f64> {
        let m = tr.model.inputs();
        match (self.law, &self.fb) {
            (Law::Static(_), Some(fb)) => fb.controls(tr, x0, x0),
            (Law::Dynamic(c), _) => {
                let u = &c.ck * &self.xk;
                (0..m).map(|i| u[(i, 0)]).collect()
            }
            _ => vec![0.0; m],
        }
    }

    /// A dynamic controller: this step's affine feedback.
    fn prepare(&mut self, bdf2: bool, h: f64) -> Result<()> {
        let (Law::Dynamic(c), Some(fb)) = (self.law, self.fb.as_mut()) else {
            return Ok(());
        };
        let (alpha, xh) = if bdf2 {
            (
                1.5,
                (&self.xk * 2.0 - &self.xk_prev * 0.5) * faer::Scale(1.0 / h),
            )
        } else {
            (1.0, &self.xk * faer::Scale(1.0 / h))
        };
        let (ke, offset, sinv) = c.step_law(alpha, h, &xh)?;
        fb.k = ke;
        fb.offset = offset;
        self.pending = Some((sinv, xh));
        Ok(())
    }

    fn feedback(&self) -> Option<&Feedback> {
        self.fb.as_ref()
    }

    /// A dynamic controller's new state from the outputs the control saw
    /// (the new velocity, the extrapolated concentration `c_guess`).
    fn advance(&mut self, tr: &Transient, next: &State, c_guess: Vec<f64>) {
        let (Law::Dynamic(c), Some((sinv, xh))) = (self.law, self.pending.take()) else {
            return;
        };
        let mixed = State {
            u: next.u.clone(),
            p: next.p.clone(),
            c: c_guess,
        };
        let x = tr.deviation(&mixed);
        let xm = Mat::from_fn(x.len(), 1, |i, _| x[i]);
        let y = c.ct.transpose() * &xm;
        let new = &sinv * (&xh + &c.bk * &y);
        self.xk_prev = std::mem::replace(&mut self.xk, new);
    }

    fn xk_norm(&self) -> Option<f64> {
        matches!(self.law, Law::Dynamic(_)).then(|| self.xk.norm_l2())
    }
}

impl<'a> Transient<'a> {
    pub fn new(model: &'a dyn FlowModel) -> Self {
        let m_full = model.velocity_mass();
        let n = model.unknowns().vel_free().len();
        let m_csc = m_full.csc(n, n);
        Transient {
            g: model.gradient(),
            body: model.body(),
            m_full,
            m_csc,
            flow_lu: SymbolicCache::default(),
            conc_lu: SymbolicCache::default(),
            model,
        }
    }

    /// The steady state.
    pub fn steady(&self) -> State {
        self.model.steady()
    }

    /// The steady state plus `x` (bundle ordering: free velocity, then free
    /// concentration unknowns).
    pub fn perturbed(&self, x: &[f64]) -> State {
        let mut st = self.steady();
        let vl = self.model.unknowns().vel_free_list();
        for (k, &i) in vl.iter().enumerate() {
            st.u[i] += x[k];
        }
        for (k, &v) in self.model.conc_free_list().iter().enumerate() {
            st.c[v] += x[vl.len() + k];
        }
        st
    }

    /// `x - x_w` in the bundle's ordering.
    pub fn deviation(&self, st: &State) -> Vec<f64> {
        let w = self.steady();
        let mut x: Vec<f64> = self
            .model
            .unknowns()
            .vel_free_list()
            .iter()
            .map(|&i| st.u[i] - w.u[i])
            .collect();
        x.extend(
            self.model
                .conc_free_list()
                .iter()
                .map(|&v| st.c[v] - w.c[v]),
        );
        x
    }

    /// `||x_w||_M`, the size of the steady state (free unknowns).
    pub fn steady_norm(&self) -> f64 {
        let w = self.steady();
        let zero = State {
            u: vec![0.0; w.u.len()],
            p: vec![0.0; w.p.len()],
            c: vec![0.0; w.c.len()],
        };
        self.energy(&self.deviation(&zero)).sqrt()
    }

    /// `(x - x_w)^T M (x - x_w)`.
    pub fn energy(&self, x: &[f64]) -> f64 {
        let nvf = self.model.mz().nrows;
        let xz = Mat::from_fn(nvf, 1, |i, _| x[i]);
        let xc = Mat::from_fn(x.len() - nvf, 1, |i, _| x[nvf + i]);
        let ez = (xz.transpose() * self.model.mz().mul(false, xz.as_ref()))[(0, 0)];
        let ec = if xc.nrows() > 0 {
            (xc.transpose() * self.model.mc().mul(false, xc.as_ref()))[(0, 0)]
        } else {
            0.0
        };
        ez + ec
    }

    /// Drag, lift (with the inertia `M u_t` of the fluid) and the flux.
    fn outputs(&self, st: &State, ut: &[f64]) -> (f64, f64, f64) {
        let r = self.model.volume_residual(&st.u, &st.p);
        let mut_ = mul(&self.m_csc, ut);
        let d = self.model.dim();
        let (mut fx, mut fy) = (0.0, 0.0);
        for &n in &self.body {
            fx -= r[d * n] + mut_[d * n];
            fy -= r[d * n + 1] + mut_[d * n + 1];
        }
        (fx, fy, self.model.flux(&st.u, &st.c))
    }

    /// Integrate from `x0` with the feedback `k` (rows: the bundle's inputs;
    /// `None`: open loop, zero control). `record(sample, state)` sees every
    /// step, the initial state first.
    pub fn run(
        &self,
        x0: &State,
        k: Option<&Mat<f64>>,
        opts: &TransientOptions,
        record: &mut dyn FnMut(&Sample, &State) -> Result<()>,
    ) -> Result<()> {
        let law = match k {
            Some(k) => Law::Static(k),
            None => Law::Open,
        };
        self.run_law(x0, law, opts, record)
    }

    /// [`Transient::run`] with any control law (a dynamic controller too).
    pub fn run_law(
        &self,
        x0: &State,
        law: Law<'_>,
        opts: &TransientOptions,
        record: &mut dyn FnMut(&Sample, &State) -> Result<()>,
    ) -> Result<()> {
        if !(opts.dt > 0.0 && opts.t_end > 0.0 && opts.dt.is_finite() && opts.t_end.is_finite()) {
            return Err(Error::Input(format!(
                "--dt and --t-end must be positive, got {} and {}",
                opts.dt, opts.t_end
            )));
        }
        let steps = (opts.t_end / opts.dt).round().max(1.0) as usize;
        let h = opts.t_end / steps as f64;
        let mut controls = Controls::new(self, law);
        let (mut prev, mut cur) = (x0.clone(), x0.clone());
        let zero_ut = vec![0.0; cur.u.len()];
        let ctrl = controls.initial(self, &cur);
        record(
            &self.sample(0.0, &cur, &zero_ut, ctrl, 0, controls.xk_norm())?,
            &cur,
        )?;
        for step in 1..=steps {
            let bdf2 = step > 1;
            // extrapolated state: the start of Newton and the feedback's input
            let guess = if bdf2 {
                extrapolate(&cur, &prev)
            } else {
                cur.clone()
            };
            controls.prepare(bdf2, h)?;
            let c_guess = guess.c.clone();
            let t = step as f64 * h;
            let (mut next, newton, ctrl) =
                self.flow_step(controls.feedback(), &cur, &prev, guess, h, bdf2, opts, t)?;
            controls.advance(self, &next, c_guess);
            next.c = self.concentration_step(&next.u, &cur.c, &prev.c, h, bdf2)?;
            let ut = velocity_rate(&next, &cur, &prev, h, bdf2);
            record(
                &self.sample(t, &next, &ut, ctrl, newton, controls.xk_norm())?,
                &next,
            )?;
            prev = std::mem::replace(&mut cur, next);
        }
        Ok(())
    }

    /// The record of one time: energy of the deviation, forces, output
    /// functional, the controls applied (an error when the energy is not
    /// finite: the run blew up).
    fn sample(
        &self,
        t: f64,
        st: &State,
        ut: &[f64],
        u: Vec<f64>,
        newton: usize,
        xk_norm: Option<f64>,
    ) -> Result<Sample> {
        let (drag, lift, q) = self.outputs(st, ut);
        let energy = self.energy(&self.deviation(st));
        if !energy.is_finite() {
            return Err(Error::Numerical(format!(
                "the nonlinear simulation blew up at t = {t:.4}"
            )));
        }
        Ok(Sample {
            t,
            energy,
            drag,
            lift,
            q,
            u,
            newton,
            xk_norm,
        })
    }

    /// `F = ∂R/∂u` on the Newton unknowns (free velocity rows, then the
    /// pressure rows): the residual is affine in the Robin data, so column
    /// `j` is `R(x_w; e_j) - R(x_w; 0)`.
    fn control_derivative(&self, m: usize) -> Mat<f64> {
        let (vl, np) = (
            self.model.unknowns().vel_free_list(),
            self.model.unknowns().nvert(),
        );
        let nf = vl.len();
        let w = self.steady();
        let at = |ctrl: &[f64]| self.model.residual(&w.u, &w.p, ctrl, false);
        let base = at(&vec![0.0; m]);
        let mut f = Mat::zeros(nf + np, m);
        for j in 0..m {
            let mut e = vec![0.0; m];
            e[j] = 1.0;
            let r = at(&e);
            for (k, &i) in vl.iter().enumerate() {
                f[(k, j)] = r.0[i] - base.0[i];
            }
            for k in 0..np {
                f[(nf + k, j)] = r.1[k] - base.1[k];
            }
        }
        f
    }

    /// Newton for the flow of one step from `guess`, the feedback `fb`
    /// (velocity part implicit, see the module docs) in the residual and its
    /// Jacobian. Returns the new state, the iterations and the controls at it.
    #[allow(clippy::too_many_arguments)]
    fn flow_step(
        &self,
        fb: Option<&Feedback>,
        cur: &State,
        prev: &State,
        guess: State,
        h: f64,
        bdf2: bool,
        opts: &TransientOptions,
        t: f64,
    ) -> Result<(State, usize, Vec<f64>)> {
        let m = self.model.inputs();
        // the concentration part of the feedback: at the extrapolation
        let c_at = guess.clone();
        let controls = |st: &State| match fb {
            Some(fb) => fb.controls(self, st, &c_at),
            None => vec![0.0; m],
        };
        let model = self.model;
        let (alpha, hist): (f64, Vec<f64>) = if bdf2 {
            (
                1.5,
                (0..cur.u.len())
                    .map(|i| 2.0 * cur.u[i] - 0.5 * prev.u[i])
                    .collect(),
            )
        } else {
            (1.0, cur.u.clone())
        };
        let (vl, np) = (model.unknowns().vel_free_list(), model.unknowns().nvert());
        let nf = vl.len();
        let mut st = guess;
        let mut it = 0;
        loop {
            let ctrl = controls(&st);
            let (ru0, rp, _) = model.residual(&st.u, &st.p, &ctrl, false);
            // + M (α u - hist) / h
            let du: Vec<f64> = (0..st.u.len())
                .map(|i| (alpha * st.u[i] - hist[i]) / h)
                .collect();
            let mdu = mul(&self.m_csc, &du);
            let ru: Vec<f64> = ru0.iter().zip(&mdu).map(|(a, b)| a + b).collect();
            let norm = free_norm(model.unknowns(), &ru, &rp);
            if norm <= opts.newton_tol || it >= opts.max_newton {
                if it >= opts.max_newton && norm > 1e3 * opts.newton_tol.max(1e-12) {
                    return Err(Error::Numerical(format!(
                        "time step Newton did not converge at t = {t:.4} (residual {norm:.2e} after {it} iterations): reduce --dt"
                    )));
                }
                return Ok((st, it, ctrl.clone()));
            }
            // the Jacobian only when Newton iterates (the residual alone decides)
            let mut jac = model
                .residual(&st.u, &st.p, &ctrl, true)
                .2
                .expect("asked for the Jacobian");
            for k in 0..self.m_full.vals.len() {
                jac.push(
                    self.m_full.rows[k],
                    self.m_full.cols[k],
                    alpha / h * self.m_full.vals[k],
                );
            }
            let a = newton_matrix(model.unknowns(), &jac, &self.g);
            let mut rhs = vec![0.0; nf + np];
            for (k, &i) in vl.iter().enumerate() {
                rhs[k] = -ru[i];
            }
            for (k, v) in rp.iter().enumerate() {
                rhs[nf + k] = -v;
            }
            let name = "time step Navier-Stokes Jacobian";
            let dx = match fb {
                None => self.flow_lu.solve(name, &a, &rhs)?,
                Some(fb) => {
                    // J dx - F K_z dx = rhs (the controls' velocity part moves with dx)
                    let b = Mat::from_fn(rhs.len(), 1 + m, |i, j| {
                        if j == 0 {
                            rhs[i]
                        } else {
                            fb.f[(i, j - 1)]
                        }
                    });
                    let jinv = self.flow_lu.solve_many(name, &a, b)?;
                    fb.woodbury(nf, &jinv)?
                }
            };
            for (k, &i) in vl.iter().enumerate() {
                st.u[i] += dx[k];
            }
            for k in 0..np {
                st.p[k] += dx[nf + k];
            }
            it += 1;
        }
    }

    /// The concentration of one step: `Mc (α c - hist) / h + A_c(u) c = 0`
    /// on the free vertices, the fixed values kept.
    fn concentration_step(
        &self,
        u: &[f64],
        c: &[f64],
        c_prev: &[f64],
        h: f64,
        bdf2: bool,
    ) -> Result<Vec<f64>> {
        let (cl, cf) = (self.model.conc_free_list(), self.model.conc_free());
        let nf = cl.len();
        if nf == 0 {
            return Ok(c.to_vec());
        }
        let (alpha, hist): (f64, Vec<f64>) = if bdf2 {
            (
                1.5,
                (0..c.len()).map(|i| 2.0 * c[i] - 0.5 * c_prev[i]).collect(),
            )
        } else {
            (1.0, c.to_vec())
        };
        let (mass, op) = self.model.concentration_operators(u);
        let nv = self.model.unknowns().nvert();
        let (mc, ac) = (mass.csc(nv, nv), op.csc(nv, nv));
        // residual at c (fixed values already right): r = Mc (α c - hist)/h + A c
        let d: Vec<f64> = (0..nv).map(|i| (alpha * c[i] - hist[i]) / h).collect();
        let (md, acv) = (mul(&mc, &d), mul(&ac, c));
        let rhs: Vec<f64> = cl.iter().map(|&v| -(md[v] + acv[v])).collect();
        let mut t = Triplets::with_capacity(mass.vals.len() + op.vals.len());
        for k in 0..mass.vals.len() {
            t.push(mass.rows[k], mass.cols[k], alpha / h * mass.vals[k]);
        }
        for k in 0..op.vals.len() {
            t.push(op.rows[k], op.cols[k], op.vals[k]);
        }
        let a = t.restrict(cf, cf, nf, nf);
        let dc = self
            .conc_lu
            .solve("time step concentration matrix", &a, &rhs)?;
        let mut out = c.to_vec();
        for (k, &v) in cl.iter().enumerate() {
            out[v] += dc[k];
        }
        Ok(out)
    }
}

/// The P2 nodes on the body's boundary edges (Γ_r, control arcs on it included).
fn body_nodes(s: &crate::dofs::Space) -> Vec<usize> {
    let mut on = vec![false; s.nnodes()];
    for (a, b, e, tag) in s.boundary_edges.iter().copied() {
        if tag.kind == Boundary::Obstacle {
            on[a] = true;
            on[b] = true;
            on[e] = true;
        }
    }
    (0..on.len()).filter(|&n| on[n]).collect()
}

fn extrapolate(cur: &State, prev: &State) -> State {
    let f = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| 2.0 * x - y).collect();
    State {
        u: f(&cur.u, &prev.u),
        p: f(&cur.p, &prev.p),
        c: f(&cur.c, &prev.c),
    }
}

/// The assembled problem behind a bundle written by `assemble`: its mesh
/// (`mesh.msh`) and parameters (`problem.json`), the steady state computed
/// again, and a check that the matrices are the bundle's (so `K` and the
/// perturbation act on the same unknowns).
pub fn reassemble(
    b: &flowlqr::bundle::Bundle,
    log: &mut dyn FnMut(&crate::steady::NewtonStep),
) -> Result<Assembled> {
    let mesh = crate::gmsh::read_file(&bundle_mesh_file(b)?)?.mesh;
    let params = bundle_params(b, "cylinder")?;
    let a = crate::linearization::assemble(mesh, &params, log)?;
    check_same_bundle(b, &a.matrices.mz, a.matrices.bz.ncols())?;
    Ok(a)
}

/// `mesh.msh` of a bundle written by `assemble` (an error where it is not).
pub(crate) fn bundle_mesh_file(b: &flowlqr::bundle::Bundle) -> Result<std::path::PathBuf> {
    let mesh_file = b.dir.join("mesh.msh");
    if !mesh_file.is_file() {
        return Err(Error::Input(format!(
            "{}: no mesh.msh: `assemble simulate` needs a bundle written by `assemble` (its mesh, parameters and steady state)",
            b.dir.display()
        )));
    }
    Ok(mesh_file)
}

/// The physical parameters in `problem.json`; a built-in `geometry` (whose
/// `Re` is the benchmark's) takes `1/ν` from its `nu`.
pub(crate) fn bundle_params(
    b: &flowlqr::bundle::Bundle,
    geometry: &str,
) -> Result<crate::linearization::Params> {
    let par = &b.manifest.parameters;
    let get = |k: &str| -> Result<f64> {
        par.get(k).and_then(|v| v.as_f64()).ok_or_else(|| {
            Error::Input(format!(
                "{}: parameters.{k} missing in problem.json: `assemble simulate` needs a bundle written by `assemble`",
                b.dir.display()
            ))
        })
    };
    let built_in = par.get("geometry").and_then(|v| v.as_str()) == Some(geometry);
    Ok(crate::linearization::Params {
        re: if built_in {
            1.0 / get("nu")?
        } else {
            get("Re")?
        },
        sc: get("Sc")?,
        penalty: get("penalty")?,
        inflow_peak: get("inflow_peak")?,
        h_in: get("h_in")?,
        steady: Default::default(),
    })
}

/// The assembly again gives the bundle's `Mz` and its number of inputs.
pub(crate) fn check_same_bundle(
    b: &flowlqr::bundle::Bundle,
    mz: &Csc,
    inputs: usize,
) -> Result<()> {
    let same = mz.nrows == b.mz.nrows
        && mz.nnz() == b.mz.nnz()
        && mz.add_scaled(1.0, &b.mz, -1.0).max_abs() <= 1e-12 * b.mz.max_abs().max(1e-300)
        && inputs == b.bz.ncols();
    if !same {
        return Err(Error::Input(format!(
            "{}: the mesh and parameters in the bundle do not give back its Mz and Bz (was it edited, or written by another tool?)",
            b.dir.display()
        )));
    }
    Ok(())
}

/// Periodic behaviour of a run's forces over its last `fraction` of time:
/// extremes of drag and lift, and the lift's period from its upward
/// crossings of the mean (linear interpolation between samples).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Periodic {
    pub drag_max: f64,
    pub drag_min: f64,
    pub lift_max: f64,
    pub lift_min: f64,
    /// Mean period of the lift over the window (`None`: fewer than two
    /// crossings).
    pub lift_period: Option<f64>,
}

pub fn periodic(samples: &[Sample], fraction: f64) -> Periodic {
    let t_end = samples.last().map_or(0.0, |s| s.t);
    let w: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t >= (1.0 - fraction) * t_end)
        .collect();
    let fold = |f: fn(&Sample) -> f64, init: f64, m: fn(f64, f64) -> f64| {
        w.iter().map(|s| f(s)).fold(init, m)
    };
    let mean = w.iter().map(|s| s.lift).sum::<f64>() / w.len().max(1) as f64;
    let mut ups = Vec::new();
    for p in w.windows(2) {
        let (a, b) = (p[0].lift - mean, p[1].lift - mean);
        if a < 0.0 && b >= 0.0 {
            ups.push(p[0].t + (p[1].t - p[0].t) * (-a) / (b - a));
        }
    }
    Periodic {
        drag_max: fold(|s| s.drag, f64::NEG_INFINITY, f64::max),
        drag_min: fold(|s| s.drag, f64::INFINITY, f64::min),
        lift_max: fold(|s| s.lift, f64::NEG_INFINITY, f64::max),
        lift_min: fold(|s| s.lift, f64::INFINITY, f64::min),
        lift_period: (ups.len() >= 2)
            .then(|| (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::{periodic, Sample};

    #[test]
    fn period_and_extremes_of_a_sine() {
        let s: Vec<Sample> = (0..=3000)
            .map(|i| {
                let t = i as f64 * 0.001;
                Sample {
                    t,
                    energy: 0.0,
                    drag: 3.0 + 0.1 * (4.0 * t).cos(),
                    lift: 0.7 * (2.0 * std::f64::consts::PI * t / 0.3).sin(),
                    q: 0.0,
                    u: vec![],
                    newton: 0,
                    xk_norm: None,
                }
            })
            .collect();
        let p = periodic(&s, 0.5);
        assert!((p.lift_period.unwrap() - 0.3).abs() < 1e-5, "{p:?}");
        assert!(
            (p.lift_max - 0.7).abs() < 1e-4 && (p.lift_min + 0.7).abs() < 1e-4,
            "{p:?}"
        );
        assert!(p.drag_max <= 3.1 + 1e-12 && p.drag_min >= 2.9 - 1e-12);
    }
}
