//! Static equilibrium of the coupled system with the train at its start position.
//!
//! Unknowns: vehicle DOFs z. For given z the contact forces follow from the same contact
//! Newton as in the time loop, with the static track flexibility H = Bᵀ K_I⁻¹ B. The outer
//! Newton drives R(z) = K_V z − F_g − E f(z) to zero with J = K_V + E (I + D H)⁻¹ D Eᵀ.
use nalgebra::{DMatrix, DVector};

use crate::error::{Result, TtbiError};
use crate::fe::contact::ContactNewton;
use crate::fe::model::Model;
use crate::fe::sparse::Cholesky;

pub struct StaticState {
    pub u: Vec<f64>,
    pub z: Vec<f64>,
    /// Contact force of every wheel (N), prescribed loads included.
    pub f: Vec<f64>,
}

/// The static problem with K factored once, solvable for the train at any position.
pub struct Statics {
    k_fact: Cholesky,
}

impl Statics {
    pub fn new(model: &Model) -> Result<Statics> {
        Ok(Statics {
            k_fact: Cholesky::factor(model.n_dof(), &model.infra.k.triplets(), "infrastructure stiffness K")?,
        })
    }
    /// Static equilibrium with the train where it is at time t.
    pub fn solve_at(&mut self, model: &Model, t: f64) -> Result<StaticState> {
        solve_at(model, &mut self.k_fact, t)
    }
}

fn solve_at(model: &Model, k_fact: &mut Cholesky, t: f64) -> Result<StaticState> {
    let n = model.n_dof();
    let nw = model.wheels.len();
    // Unit-load responses at every wheel.
    let mut func = [(0usize, 0.0f64); 4];
    let mut b: Vec<Vec<(usize, f64)>> = Vec::with_capacity(nw);
    let mut w_cols: Vec<Vec<f64>> = Vec::with_capacity(nw);
    for w in 0..nw {
        let m = model.layout.surface_functional(model.wheel_x(w, t), &mut func);
        let bi: Vec<(usize, f64)> = func[..m].to_vec();
        let mut col = vec![0.0; n];
        for &(d, c) in &bi {
            col[d] += c;
        }
        if !bi.is_empty() {
            k_fact.solve_in_place(&mut col);
        }
        b.push(bi);
        w_cols.push(col);
    }
    let h = DMatrix::from_fn(nw, nw, |i, j| b[i].iter().map(|&(d, c)| c * w_cols[j][d]).sum::<f64>());

    let cw = &model.contact_wheels;
    let nc = cw.len();
    let prescribed: Vec<f64> = (0..nw).map(|w| model.prescribed_load(w, t)).collect();
    let mut hints = vec![0usize; nw];
    let r: Vec<f64> = (0..nw).map(|w| model.profile.at(model.wheel_x(w, t), &mut hints[w])).collect();
    // δ0 of contact wheel i without vehicle motion: r − H_cp F_p.
    let d0: Vec<f64> = cw.iter().map(|&wi| r[wi] - (0..nw).map(|j| h[(wi, j)] * prescribed[j]).sum::<f64>()).collect();
    let hcc = DMatrix::from_fn(nc, nc, |i, j| h[(cw[i], cw[j])]);

    let nz = model.n_z;
    let mut kv = DMatrix::zeros(nz, nz);
    for (v, vm) in model.vehicles.iter().enumerate() {
        let s = model.z_start[v];
        for i in 0..vm.n_dof() {
            for j in 0..vm.n_dof() {
                kv[(s + i, s + j)] = vm.k[(i, j)];
            }
        }
    }
    let fg = model.vehicle_gravity();
    let zdof: Vec<usize> = cw.iter().map(|&wi| model.wheels[wi].z_dof.unwrap()).collect();

    let mut z = DVector::zeros(nz);
    let mut f = vec![0.0; nc];
    if nc > 0 {
        // Start: the linearized problem with the contact stiffnesses given in the spec.
        let k0 = DMatrix::from_diagonal(&DVector::from_vec(model.law.stiffness.clone()));
        let a0 = (DMatrix::identity(nc, nc) + &k0 * &hcc)
            .lu()
            .solve(&k0)
            .ok_or_else(|| TtbiError::Factorization("static contact linearization singular".into()))?;
        let mut j0 = kv.clone();
        let mut rhs = fg.clone();
        let a0d0 = &a0 * DVector::from_vec(d0.clone());
        for i in 0..nc {
            rhs[zdof[i]] += a0d0[i];
            for k in 0..nc {
                j0[(zdof[i], zdof[k])] += a0[(i, k)];
            }
        }
        z = j0.lu().solve(&rhs).ok_or_else(|| {
            TtbiError::Factorization("static vehicle system singular: is every vehicle resting on its wheels?".into())
        })?;
        let weight: f64 = fg.iter().map(|x| x.abs()).sum::<f64>().max(1.0);
        let tol = 1e-11 * weight;
        let mut newton = ContactNewton::new(nc);
        let mut ok = false;
        // Rounding floor of a contact force: δ is a difference of displacements of size |z|, known
        // to ~ε|z|, so F = k δ is known to ~k ε |z|; a tolerance below it cannot be met (a light
        // vehicle with a large spring sag on a stiff contact).
        let kmax = (0..nc).map(|i| model.law.eval(i, 1e-4).1.max(model.law.stiffness[i])).fold(0.0, f64::max);
        let mut tol = tol;
        for _ in 0..100 {
            let dstar: Vec<f64> = (0..nc).map(|i| d0[i] - z[zdof[i]]).collect();
            let scale = z.amax().max(dstar.iter().fold(0.0f64, |m, d| m.max(d.abs())));
            let floor = 16.0 * f64::EPSILON * kmax * scale;
            tol = tol.max(10.0 * floor);
            let sol = newton.solve(
                &model.law,
                &hcc,
                &dstar,
                &mut f,
                (tol * 1e-3).max(floor),
                model.spec.solver.newton_max_iterations,
            );
            if !sol.converged {
                return Err(TtbiError::Divergence(format!(
                    "static equilibrium: contact Newton failed at wheelset {}",
                    cw[sol.worst]
                )));
            }
            let mut res = &kv * &z - &fg;
            for i in 0..nc {
                res[zdof[i]] -= f[i];
            }
            let rn = res.amax();
            if rn <= tol {
                ok = true;
                break;
            }
            let dl = newton.penetrations().to_vec();
            let dk = DMatrix::from_diagonal(&DVector::from_fn(nc, |i, _| model.law.eval(i, dl[i]).1));
            let a = (DMatrix::identity(nc, nc) + &dk * &hcc)
                .lu()
                .solve(&dk)
                .ok_or_else(|| TtbiError::Factorization("static contact tangent singular".into()))?;
            let mut jac = kv.clone();
            for i in 0..nc {
                for k in 0..nc {
                    jac[(zdof[i], zdof[k])] += a[(i, k)];
                }
            }
            let dz = jac.lu().solve(&res).ok_or_else(|| {
                TtbiError::Divergence(
                    "static equilibrium: a wheel lifts off at the start position; the vehicle has no support".into(),
                )
            })?;
            z -= dz;
        }
        if !ok {
            return Err(TtbiError::Divergence("static equilibrium did not converge in 100 Newton iterations".into()));
        }
    }
    let mut f_all = prescribed.clone();
    for (i, &wi) in cw.iter().enumerate() {
        f_all[wi] = f[i];
    }
    let mut u = vec![0.0; n];
    for w in 0..nw {
        if f_all[w] == 0.0 || b[w].is_empty() {
            continue;
        }
        for d in 0..n {
            u[d] -= w_cols[w][d] * f_all[w];
        }
    }
    Ok(StaticState { u, z: z.iter().cloned().collect(), f: f_all })
}
