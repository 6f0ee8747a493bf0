//! The linearized reactor system: matrices against finite differences and
//! invariants, outputs against analytic values, the bundle through `solve`'s
//! loader.

mod common;
use assemble::assembly::{
    concentration_operators, coupling, flow_residual, velocity_mass, FlowData,
};
use assemble::dofs::Space;
use assemble::geometry::Reactor;
use assemble::levels::level;
use assemble::linearization::{assemble, check_rank, flux, forces, Params, ReactorData};
use assemble::mesh::Tag;
use assemble::steady::{solve_flow, SteadyOptions};
use flowlqr::sparse::Csc;

fn tiny() -> assemble::mesh::Mesh {
    level("tiny").unwrap().build(&Reactor::default()).unwrap()
}

fn mulv(a: &Csc, x: &[f64]) -> Vec<f64> {
    assemble::steady::mul(a, x)
}

fn rnd(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        })
        .collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn mass_matrices_are_spd_and_sum_to_the_area() {
    let r = Reactor::default();
    let s = Space::new(tiny());
    let n = s.nnodes();
    let mz = velocity_mass(&s).csc(2 * n, 2 * n);
    let (m1, _) = concentration_operators(&s, 1.0, &vec![0.0; 2 * n]);
    let m1 = m1.csc(s.nvert(), s.nvert());
    // u = e_x everywhere: u^T M u = area
    let ex: Vec<f64> = (0..2 * n)
        .map(|i| if i % 2 == 0 { 1.0 } else { 0.0 })
        .collect();
    let q: f64 = mulv(&mz, &ex).iter().zip(&ex).map(|(a, b)| a * b).sum();
    assert!((q - r.area()).abs() < 1e-12 * r.area(), "{q}");
    let one = vec![1.0; s.nvert()];
    let q1: f64 = mulv(&m1, &one).iter().sum();
    assert!((q1 - r.area()).abs() < 1e-12 * r.area(), "{q1}");
    for m in [&mz, &m1] {
        assert!(m.asymmetry() <= 1e-14 * m.max_abs());
        // positive on random vectors, and Cholesky through a dense check on the small one
        for seed in 0..5 {
            let x = rnd(m.nrows, seed);
            let v: f64 = mulv(m, &x).iter().zip(&x).map(|(a, b)| a * b).sum();
            assert!(v > 0.0);
        }
    }
    let d = m1.to_dense();
    assert!(
        d.llt(faer::Side::Lower).is_ok(),
        "P1 mass not positive definite"
    );
}

fn reactor_flow(re: f64) -> (Space, Params, assemble::steady::SteadyFlow) {
    let s = Space::new(tiny());
    let p = Params {
        re,
        ..Default::default()
    };
    let rd = ReactorData::new(&s, &p);
    let m = &s.mesh;
    let robin = |t: &Tag, a: usize, b: usize, x: f64, _: [f64; 2]| rd.robin(m, t, a, b, x);
    let data = FlowData {
        nu: p.nu(),
        eps: p.penalty,
        convection: true,
        robin: &robin,
        force: None,
        traction: None,
    };
    let f = solve_flow(
        &s,
        &data,
        &rd.velocity_bc(&s),
        &SteadyOptions::default(),
        &mut |_| {},
    )
    .unwrap();
    (s, p, f)
}

#[test]
fn az_is_the_jacobian_of_the_discrete_residual() {
    let (s, p, f) = reactor_flow(30.0);
    let rd = ReactorData::new(&s, &p);
    let m = &s.mesh;
    let robin = |t: &Tag, a: usize, b: usize, x: f64, _: [f64; 2]| rd.robin(m, t, a, b, x);
    let data = FlowData {
        nu: p.nu(),
        eps: p.penalty,
        convection: true,
        robin: &robin,
        force: None,
        traction: None,
    };
    let n2 = 2 * s.nnodes();
    let jac = flow_residual(&s, &data, &f.u, &f.p, true)
        .jac
        .unwrap()
        .csc(n2, n2);
    for seed in 1..4 {
        // direction on the free unknowns only
        let mut d = rnd(n2, seed);
        for i in 0..n2 {
            if s.vel_free[i] == usize::MAX {
                d[i] = 0.0;
            }
        }
        let h = 1e-6;
        let up: Vec<f64> = f.u.iter().zip(&d).map(|(u, d)| u + h * d).collect();
        let um: Vec<f64> = f.u.iter().zip(&d).map(|(u, d)| u - h * d).collect();
        let rp = flow_residual(&s, &data, &up, &f.p, false).ru;
        let rm = flow_residual(&s, &data, &um, &f.p, false).ru;
        let fd: Vec<f64> = rp
            .iter()
            .zip(&rm)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let jd = mulv(&jac, &d);
        let err: Vec<f64> = fd.iter().zip(&jd).map(|(a, b)| a - b).collect();
        // the residual is quadratic in u: central differences are exact up to rounding
        assert!(
            norm(&err) < 1e-7 * norm(&jd),
            "FD {} vs J {}",
            norm(&err),
            norm(&jd)
        );
    }
    // the bundle's Az is minus the free block, and the convection part matters
    let asm = assemble(
        tiny(),
        &Params {
            re: 30.0,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    let nvf = s.vel_free_list.len();
    let x = rnd(nvf, 9);
    let mut xf = vec![0.0; n2];
    for (k, &i) in s.vel_free_list.iter().enumerate() {
        xf[i] = x[k];
    }
    let jx = mulv(&jac, &xf);
    let ax = mulv(&asm.matrices.az, &x);
    let e: f64 = s
        .vel_free_list
        .iter()
        .enumerate()
        .map(|(k, &i)| (ax[k] + jx[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(e < 1e-10 * norm(&ax), "Az != -J_ff: {e}");
    let stokes = FlowData {
        convection: false,
        ..data
    };
    let js = flow_residual(&s, &stokes, &f.u, &f.p, true)
        .jac
        .unwrap()
        .csc(n2, n2);
    let jsx = mulv(&js, &xf);
    let diff: f64 = jx
        .iter()
        .zip(&jsx)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        diff > 1e-3 * norm(&jx),
        "convection part missing from the Jacobian"
    );
}

#[test]
fn rw_is_the_derivative_of_the_concentration_residual_in_w() {
    let (s, p, f) = reactor_flow(5.0);
    let kappa = p.kappa();
    let cw: Vec<f64> = s
        .mesh
        .vertices
        .iter()
        .map(|x| (x[0] * 0.3).sin() + x[1] * x[1] * 0.1)
        .collect();
    let n2 = 2 * s.nnodes();
    let rw = coupling(&s, &cw).csc(s.nvert(), n2);
    let nv = s.nvert();
    let res = |w: &[f64]| {
        let (_, op) = concentration_operators(&s, kappa, w);
        mulv(&op.csc(nv, nv), &cw)
    };
    let d = rnd(n2, 4);
    let h = 1e-3;
    let wp: Vec<f64> = f.u.iter().zip(&d).map(|(u, d)| u + h * d).collect();
    let (r1, r0) = (res(&wp), res(&f.u));
    let fd: Vec<f64> = r1.iter().zip(&r0).map(|(a, b)| (a - b) / h).collect();
    let rd = mulv(&rw, &d);
    let err: Vec<f64> = fd.iter().zip(&rd).map(|(a, b)| a - b).collect();
    // linear in w: exact up to rounding
    assert!(
        norm(&err) < 1e-8 * norm(&rd),
        "{} vs {}",
        norm(&err),
        norm(&rd)
    );
}

#[test]
fn bz_is_the_derivative_of_the_residual_in_the_control() {
    let asm = assemble(
        tiny(),
        &Params {
            re: 10.0,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    let s = &asm.space;
    let p = &asm.params;
    let rd = ReactorData::new(s, p);
    let m = &s.mesh;
    assert_eq!(asm.matrices.bz.ncols(), 2);
    for k in 0..2u16 {
        let delta = 0.25;
        let robin = |t: &Tag, a: usize, b: usize, x: f64, _: [f64; 2]| {
            let mut g = rd.robin(m, t, a, b, x);
            if t.control == Some(k + 1) {
                let gk = rd.controls[k as usize].at(m, a, b, x);
                g[0] += delta * gk[0];
                g[1] += delta * gk[1];
            }
            g
        };
        let robin0 = |t: &Tag, a: usize, b: usize, x: f64, _: [f64; 2]| rd.robin(m, t, a, b, x);
        let mk = |r: &dyn Fn(&Tag, usize, usize, f64, [f64; 2]) -> [f64; 2]| {
            let data = FlowData {
                nu: p.nu(),
                eps: p.penalty,
                convection: true,
                robin: r,
                force: None,
                traction: None,
            };
            flow_residual(s, &data, &asm.flow.u, &asm.flow.p, false).ru
        };
        let (r1, r0) = (mk(&robin), mk(&robin0));
        let mut err = 0.0f64;
        let mut scale = 0.0f64;
        for (j, &i) in s.vel_free_list.iter().enumerate() {
            let fd = -(r1[i] - r0[i]) / delta;
            err = err.max((fd - asm.matrices.bz[(j, k as usize)]).abs());
            scale = scale.max(asm.matrices.bz[(j, k as usize)].abs());
        }
        assert!(scale > 1.0, "Bz column {k} is empty");
        assert!(err < 1e-9 * scale, "Bz column {k}: {err}");
        // the input acts on its own half of the inflow only: the two columns
        // share only the node between the segments (its two components)
        let other = 1 - k as usize;
        let shared = (0..asm.matrices.bz.nrows())
            .filter(|&j| {
                asm.matrices.bz[(j, k as usize)] != 0.0 && asm.matrices.bz[(j, other)] != 0.0
            })
            .count();
        assert!(shared <= 2, "{shared} rows shared by both inputs");
    }
}

#[test]
fn g_has_full_column_rank_and_the_divergence_of_w_vanishes() {
    let asm = assemble(
        tiny(),
        &Params {
            re: 10.0,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    check_rank(&asm.matrices.mz, &asm.matrices.g).unwrap();
    // dropping the do-nothing outflow (all Dirichlet) would make constants a kernel:
    // a G with one column duplicated is caught
    let mut g2 = asm.matrices.g.clone();
    let (c0, c1) = (g2.colptr[0], g2.colptr[1]);
    let (r, v): (Vec<usize>, Vec<f64>) = (g2.rowidx[c0..c1].to_vec(), g2.vals[c0..c1].to_vec());
    let (d0, d1) = (g2.colptr[1], g2.colptr[2]);
    if d1 - d0 == c1 - c0 {
        g2.rowidx[d0..d1].copy_from_slice(&r);
        g2.vals[d0..d1].copy_from_slice(&v);
        assert!(check_rank(&asm.matrices.mz, &g2).is_err());
    }
    // G^T w restricted to free rows plus the fixed part: the discrete divergence of the steady state is ~0
    let s = &asm.space;
    let rp = flow_residual(
        s,
        &FlowData {
            nu: 0.1,
            eps: 1e-3,
            convection: true,
            robin: &|_, _, _, _, _| [0.0; 2],
            force: None,
            traction: None,
        },
        &asm.flow.u,
        &asm.flow.p,
        false,
    )
    .rp;
    assert!(norm(&rp) < 1e-9, "divergence residual {}", norm(&rp));
}

fn channel(nx: usize, ny: usize, len: f64) -> assemble::mesh::Mesh {
    common::channel(nx, ny, len, 1.0)
}

#[test]
fn forces_on_a_poiseuille_wall_are_exact() {
    // u = 4 y (1 - y), p = 8 ν (L - x): the fluid drags the lower wall forward
    // with ν u_y(0) L = 4 ν L and pushes it down with ∫ p dx = 4 ν L^2. Here Γ_r
    // touches Γ_in at (0, 0), so the residual functional also sees the inflow
    // traction p = 8 ν L against the corner node's P2 function on the first
    // inflow edge, ∫ φ ds = h/6 (the reactor's obstacle is closed: no corner term)
    let len = 3.0;
    for (re, ny) in [(1.0, 4), (20.0, 6)] {
        let asm = assemble(
            channel(12, ny, len),
            &Params {
                re,
                ..Default::default()
            },
            &mut |_| {},
        )
        .unwrap();
        let nu = 1.0 / re;
        let h = 1.0 / ny as f64;
        let expect = 4.0 * nu * len - 8.0 * nu * len * h / 6.0;
        assert!(
            (asm.drag - expect).abs() < 1e-9,
            "drag {} vs {}",
            asm.drag,
            expect
        );
        assert!(
            (asm.lift + 4.0 * nu * len * len).abs() < 1e-9,
            "lift {} vs {}",
            asm.lift,
            -4.0 * nu * len * len
        );
        let _ = forces;
    }
}

#[test]
fn flux_output_matches_an_analytic_flux() {
    // c = a y on the channel: κ ∂_n c = -κ a on the lower wall (n = -e_y), so
    // the flux through Γ_r is -a L; w = Poiseuille has w·∇c = 0
    let len = 3.0;
    let asm = assemble(
        channel(12, 4, len),
        &Params {
            re: 2.0,
            sc: 3.0,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    let s = &asm.space;
    let a = 1.7;
    let c: Vec<f64> = s.mesh.vertices.iter().map(|x| a * x[1]).collect();
    let q = flux(s, asm.params.kappa(), &asm.flow.u, &c);
    assert!((q + a * len).abs() < 1e-10, "{q} vs {}", -a * len);
    // Cc is this functional on the free unknowns (c = a y vanishes on Γ_r but not on Γ_in)
    let mut c_free = c.clone();
    for v in 0..s.nvert() {
        if s.conc_fixed[v] {
            c_free[v] = 0.0;
        }
    }
    let qf = flux(s, asm.params.kappa(), &asm.flow.u, &c_free);
    let cc: f64 = s
        .conc_free_list
        .iter()
        .enumerate()
        .map(|(k, &v)| asm.matrices.cc[(0, k)] * c[v])
        .sum();
    assert!((cc - qf).abs() < 1e-10 * qf.abs().max(1.0), "{cc} vs {qf}");
    // and the reported q is the functional at c_w
    assert!(
        (asm.q - flux(s, asm.params.kappa(), &asm.flow.u, &asm.cw)).abs()
            < 1e-10 * asm.q.abs().max(1.0)
    );
}

#[test]
fn flux_converges_under_refinement() {
    // the steady flux q through the obstacle: successive differences shrink
    let r = Reactor::default();
    let qs: Vec<f64> = ["coarse", "tiny", "small", "medium"]
        .iter()
        .map(|l| {
            let m = level(l).unwrap().build(&r).unwrap();
            assemble(
                m,
                &Params {
                    re: 1.0,
                    sc: 10.0,
                    ..Default::default()
                },
                &mut |_| {},
            )
            .unwrap()
            .q
        })
        .collect();
    let d: Vec<f64> = qs.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    eprintln!("q {qs:?} differences {d:?}");
    assert!(
        qs.iter().all(|q| *q < 0.0),
        "concentration flows into the obstacle: ∂_n c < 0"
    );
    assert!(d[2] < 0.5 * d[1] && d[1] < d[0], "{d:?}");
}

#[test]
fn a_mesh_without_outflow_or_obstacle_is_refused() {
    use assemble::geometry::Side;
    use assemble::mesh::Boundary;
    let closed = common::square(|s| {
        if s == Side::Bottom {
            Boundary::Obstacle
        } else {
            Boundary::Wall
        }
    });
    let e = assemble(closed, &Params::default(), &mut |_| {})
        .err()
        .unwrap();
    assert!(e.to_string().contains("no outflow"), "{e}");
    assert_eq!(e.exit_code(), 2);
    let no_obstacle = common::square(|s| {
        if s == Side::Right {
            Boundary::Outflow
        } else {
            Boundary::Wall
        }
    });
    let e = assemble(no_obstacle, &Params::default(), &mut |_| {})
        .err()
        .unwrap();
    assert!(e.to_string().contains("obstacle"), "{e}");
}
