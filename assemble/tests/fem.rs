//! Finite elements: quadrature, exactness, convergence rates of manufactured
//! solutions (Stokes, Navier-Stokes, diffusion-convection).

mod common;
use assemble::assembly::{integrate, FlowData};
use assemble::dofs::Space;
use assemble::elements::{p1_eval, p2_eval};
use assemble::mesh::{Boundary, Tag};
use assemble::quadrature::{collapsed, radon7, Rule};
use assemble::steady::{solve_concentration, solve_flow, SteadyOptions};
use common::zero_robin;

fn fact(n: u32) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

fn check_rule(rule: &Rule, degree: u32) {
    // ∫_T x^a y^b over the reference triangle = a! b! / (a + b + 2)!
    for a in 0..=degree {
        for b in 0..=degree - a {
            let exact = fact(a) * fact(b) / fact(a + b + 2);
            let q: f64 = rule
                .points
                .iter()
                .zip(&rule.weights)
                .map(|(l, w)| 0.5 * w * l[1].powi(a as i32) * l[2].powi(b as i32))
                .sum();
            assert!(
                (q - exact).abs() < 1e-15 + 1e-13 * exact,
                "x^{a} y^{b}: {q} vs {exact}"
            );
        }
    }
}

#[test]
fn quadrature_rules_are_exact_to_their_degree() {
    check_rule(&radon7(), 5);
    for d in [1, 4, 6, 9, 12] {
        check_rule(&collapsed(d as usize), d);
    }
    // and not beyond: radon7 misses a degree-6 monomial
    let r = radon7();
    let q: f64 = r
        .points
        .iter()
        .zip(&r.weights)
        .map(|(l, w)| 0.5 * w * l[1].powi(6))
        .sum();
    assert!((q - fact(6) / fact(8)).abs() > 1e-8);
}

fn channel(nx: usize, ny: usize, len: f64) -> Space {
    Space::new(common::channel(nx, ny, len, 1.0))
}

#[test]
fn poiseuille_is_reproduced_to_rounding() {
    let s = channel(8, 4, 4.0);
    for (nu, conv) in [(1.0, false), (0.1, true), (0.01, true)] {
        let data = FlowData {
            nu,
            eps: 1.0,
            convection: conv,
            robin: &zero_robin,
            force: None,
            traction: None,
        };
        let mut ubc = vec![0.0; 2 * s.nnodes()];
        for (n, x) in s.nodes.iter().enumerate() {
            if x[0] == 0.0 {
                ubc[2 * n] = 4.0 * x[1] * (1.0 - x[1]);
            }
        }
        let f = solve_flow(&s, &data, &ubc, &SteadyOptions::default(), &mut |_| {}).unwrap();
        let mut err: f64 = 0.0;
        for (n, x) in s.nodes.iter().enumerate() {
            err = err
                .max((f.u[2 * n] - 4.0 * x[1] * (1.0 - x[1])).abs())
                .max(f.u[2 * n + 1].abs());
        }
        for (v, x) in s.mesh.vertices.iter().enumerate() {
            err = err.max((f.p[v] - 8.0 * nu * (4.0 - x[0])).abs());
        }
        assert!(err < 1e-11, "nu {nu}: max error {err}");
    }
}

use std::f64::consts::PI;

fn unit_square(n: usize) -> Space {
    Space::new(common::channel(n, n, 1.0, 1.0))
}

fn u_ex(x: [f64; 2]) -> [f64; 2] {
    let (sx, cx, sy, cy) = (
        (PI * x[0]).sin(),
        (PI * x[0]).cos(),
        (PI * x[1]).sin(),
        (PI * x[1]).cos(),
    );
    [PI * sx * cy, -PI * cx * sy]
}
fn grad_u_ex(x: [f64; 2]) -> [[f64; 2]; 2] {
    let (sx, cx, sy, cy) = (
        (PI * x[0]).sin(),
        (PI * x[0]).cos(),
        (PI * x[1]).sin(),
        (PI * x[1]).cos(),
    );
    let p2 = PI * PI;
    [[p2 * cx * cy, -p2 * sx * sy], [p2 * sx * sy, -p2 * cx * cy]]
}
fn p_ex(x: [f64; 2]) -> f64 {
    (PI * x[0]).cos() * (PI * x[1]).cos()
}

/// Errors (velocity L2, velocity H1 seminorm, pressure L2) of the manufactured flow.
fn flow_errors(n: usize, nu: f64, convection: bool) -> [f64; 3] {
    let s = unit_square(n);
    let force = move |x: [f64; 2]| {
        let u = u_ex(x);
        let (sx, cx, sy, cy) = (
            (PI * x[0]).sin(),
            (PI * x[0]).cos(),
            (PI * x[1]).sin(),
            (PI * x[1]).cos(),
        );
        let c = if convection { 1.0 } else { 0.0 };
        [
            2.0 * nu * PI * PI * u[0] + c * PI.powi(3) * sx * cx - PI * sx * cy,
            2.0 * nu * PI * PI * u[1] + c * PI.powi(3) * sy * cy - PI * cx * sy,
        ]
    };
    let traction = move |x: [f64; 2]| {
        let g = grad_u_ex(x);
        [nu * g[0][0] - p_ex(x), nu * g[1][0]]
    };
    let data = FlowData {
        nu,
        eps: 1.0,
        convection,
        robin: &zero_robin,
        force: Some(&force),
        traction: Some(&traction),
    };
    let mut ubc = vec![0.0; 2 * s.nnodes()];
    for (k, x) in s.nodes.iter().enumerate() {
        let u = u_ex(*x);
        ubc[2 * k] = u[0];
        ubc[2 * k + 1] = u[1];
    }
    let f = solve_flow(&s, &data, &ubc, &SteadyOptions::default(), &mut |_| {}).unwrap();
    let rule = collapsed(10);
    let l2u = integrate(&s, &rule, |_, n6, pt| {
        let ue = u_ex(pt.x);
        (0..2)
            .map(|d| {
                let loc: [f64; 6] = std::array::from_fn(|i| f.u[2 * n6[i] + d]);
                (p2_eval(pt, &loc).0 - ue[d]).powi(2)
            })
            .sum()
    });
    let h1u = integrate(&s, &rule, |_, n6, pt| {
        let ge = grad_u_ex(pt.x);
        (0..2)
            .map(|d| {
                let loc: [f64; 6] = std::array::from_fn(|i| f.u[2 * n6[i] + d]);
                let g = p2_eval(pt, &loc).1;
                (g[0] - ge[d][0]).powi(2) + (g[1] - ge[d][1]).powi(2)
            })
            .sum()
    });
    let l2p = integrate(&s, &rule, |e, _, pt| {
        let t = s.mesh.triangles[e];
        let loc = [f.p[t[0]], f.p[t[1]], f.p[t[2]]];
        (p1_eval(pt, &loc).0 - p_ex(pt.x)).powi(2)
    });
    [l2u.sqrt(), h1u.sqrt(), l2p.sqrt()]
}

fn orders(errs: &[[f64; 3]]) -> Vec<[f64; 3]> {
    errs.windows(2)
        .map(|w| std::array::from_fn(|k| (w[0][k] / w[1][k]).log2()))
        .collect()
}

/// Orders of the last refinement: velocity L2 ~ h^3, H1 ~ h^2, pressure L2 ~ h^2.
fn assert_taylor_hood_rates(what: &str, nu: f64, convection: bool) {
    let errs: Vec<[f64; 3]> = [4, 8, 16, 32]
        .iter()
        .map(|&n| flow_errors(n, nu, convection))
        .collect();
    let o = orders(&errs);
    let last = o.last().unwrap();
    eprintln!("{what} errors {errs:?}\norders {o:?}");
    assert!(
        last[0] > 2.8 && last[0] < 3.3,
        "{what}: velocity L2 order {}",
        last[0]
    );
    assert!(
        last[1] > 1.85 && last[1] < 2.3,
        "{what}: velocity H1 order {}",
        last[1]
    );
    assert!(last[2] > 1.8, "{what}: pressure L2 order {}", last[2]);
}

#[test]
fn stokes_converges_at_taylor_hood_rates() {
    assert_taylor_hood_rates("Stokes", 1.0, false);
}

/// ν = 0.2 (Re ≈ 16 on the velocity scale π): at ν = 0.05 the discrete
/// problem with this tangential do-nothing outflow has several solutions and
/// Newton from Stokes finds another one on fine meshes.
#[test]
fn navier_stokes_converges_at_taylor_hood_rates() {
    assert_taylor_hood_rates("Navier-Stokes", 0.2, true);
}

fn c_ex(x: [f64; 2]) -> f64 {
    (PI * x[0]).sin() * (PI * x[1]).cos() + x[0]
}
fn grad_c_ex(x: [f64; 2]) -> [f64; 2] {
    [
        PI * (PI * x[0]).cos() * (PI * x[1]).cos() + 1.0,
        -PI * (PI * x[0]).sin() * (PI * x[1]).sin(),
    ]
}

fn concentration_error(n: usize, kappa: f64) -> f64 {
    let s = unit_square(n);
    let mut w = vec![0.0; 2 * s.nnodes()];
    for (k, x) in s.nodes.iter().enumerate() {
        let u = u_ex(*x);
        w[2 * k] = u[0];
        w[2 * k + 1] = u[1];
    }
    let f = move |x: [f64; 2]| {
        let u = u_ex(x);
        let g = grad_c_ex(x);
        2.0 * kappa * PI * PI * (PI * x[0]).sin() * (PI * x[1]).cos() + u[0] * g[0] + u[1] * g[1]
    };
    let on = |t: &Tag| matches!(t.kind, Boundary::Wall | Boundary::Outflow);
    let h = move |x: [f64; 2]| {
        let g = grad_c_ex(x);
        if (x[0] - 1.0).abs() < 1e-12 {
            kappa * g[0]
        } else {
            kappa * g[1]
        }
    };
    let load = assemble::assembly::p1_load(&s, Some(&f), Some((&on, &h)));
    let cbc: Vec<f64> = s.mesh.vertices.iter().map(|x| c_ex(*x)).collect();
    let (c, res) = solve_concentration(&s, kappa, &w, &cbc, &load).unwrap();
    assert!(res < 1e-10);
    integrate(&s, &collapsed(8), |e, _, pt| {
        let t = s.mesh.triangles[e];
        (p1_eval(pt, &[c[t[0]], c[t[1]], c[t[2]]]).0 - c_ex(pt.x)).powi(2)
    })
    .sqrt()
}

#[test]
fn diffusion_convection_converges_at_p1_rate() {
    let errs: Vec<f64> = [4, 8, 16, 32, 64]
        .iter()
        .map(|&n| concentration_error(n, 0.1))
        .collect();
    let o: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("concentration errors {errs:?} orders {o:?}");
    let last = *o.last().unwrap();
    assert!(last > 1.85 && last < 2.3, "concentration L2 order {last}");
}

#[test]
fn p1_reproduces_linear_concentrations() {
    // w = 0 would be trivial: take a constant wind; c = 1 + 2x - 3y solves
    // -κΔc + w·∇c = w·∇c (source) with its own Neumann data
    let s = unit_square(6);
    let wind = [0.7, -0.4];
    let mut w = vec![0.0; 2 * s.nnodes()];
    for k in 0..s.nnodes() {
        w[2 * k] = wind[0];
        w[2 * k + 1] = wind[1];
    }
    let kappa = 0.3;
    let f = move |_: [f64; 2]| wind[0] * 2.0 - wind[1] * 3.0;
    let on = |t: &Tag| matches!(t.kind, Boundary::Wall | Boundary::Outflow);
    let h = move |x: [f64; 2]| {
        if (x[0] - 1.0).abs() < 1e-12 {
            kappa * 2.0
        } else {
            kappa * -3.0
        }
    };
    let load = assemble::assembly::p1_load(&s, Some(&f), Some((&on, &h)));
    let cl = |x: [f64; 2]| 1.0 + 2.0 * x[0] - 3.0 * x[1];
    let cbc: Vec<f64> = s.mesh.vertices.iter().map(|x| cl(*x)).collect();
    let (c, _) = solve_concentration(&s, kappa, &w, &cbc, &load).unwrap();
    let err = s
        .mesh
        .vertices
        .iter()
        .zip(&c)
        .map(|(x, v)| (v - cl(*x)).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-12, "{err}");
}
