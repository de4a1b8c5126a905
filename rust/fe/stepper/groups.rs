//! Which runs step together: runs whose effective infrastructure matrix is identical (same
//! DOF positions and running surface, same K, M, C bit for bit, same dt, β, γ and column
//! truncation tolerance: one `InfraFingerprint`, decided from the assembled model, not from
//! the inputs) are grouped and stepped in lockstep through one factorization; the others run
//! alone. Results come back in input order.
use std::collections::HashMap;

use super::{run_ensemble, MemberError, Progress, RunOutput, MAX_ENSEMBLE};
use crate::fe::assembly::Csc;
use crate::fe::model::Model;

/// Everything the shared part of an ensemble (K̂_I and its factor, the Newmark right-hand
/// side, the column cache) depends on, as bits: two models with equal fingerprints have the
/// same effective infrastructure matrix, so one factor and one column cache serve both.
/// Equality and hashing are bitwise (f64 as its bits: −0 ≠ +0, and NaN equals itself).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct InfraFingerprint {
    /// dt, β, γ and the column truncation tolerance.
    solver: [u64; 4],
    dof_x: Vec<u64>,
    /// Length of every running-surface element (the column cache's eviction margin).
    surface: Vec<u64>,
    /// K, M and C: order, pattern and values; C's low-rank part.
    matrices: [MatrixBits; 3],
    low_rank: Vec<u64>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct MatrixBits {
    n: usize,
    col_ptr: Vec<u32>,
    row_idx: Vec<u32>,
    val: Vec<u64>,
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

impl MatrixBits {
    fn of(c: &Csc) -> MatrixBits {
        MatrixBits { n: c.n, col_ptr: c.col_ptr.to_vec(), row_idx: c.row_idx.to_vec(), val: bits(&c.val) }
    }
}

impl InfraFingerprint {
    pub fn of(m: &Model) -> InfraFingerprint {
        let s = &m.spec.solver;
        let inf = &m.infra;
        InfraFingerprint {
            solver: [s.dt_s, s.newmark_beta, s.newmark_gamma, s.response_drop_tolerance].map(f64::to_bits),
            dof_x: bits(&m.layout.dof_x),
            surface: m.layout.surface.iter().map(|e| e.length.to_bits()).collect(),
            matrices: [MatrixBits::of(&inf.k), MatrixBits::of(&inf.m), MatrixBits::of(&inf.c)],
            low_rank: inf.c_low_rank.bits(),
        }
    }
}

/// Groups of model indices (in order of first appearance), each at most `max` members, whose
/// models share one `InfraFingerprint`.
pub fn groups(models: &[&Model], max: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    // The open (not yet full) group of each fingerprint.
    let mut open: HashMap<InfraFingerprint, usize> = HashMap::new();
    for (i, m) in models.iter().enumerate() {
        let key = InfraFingerprint::of(m);
        match open.get(&key) {
            Some(&g) if out[g].len() < max.max(1) => out[g].push(i),
            _ => {
                open.insert(key, out.len());
                out.push(vec![i]);
            }
        }
    }
    out
}

/// Run every model; lockstep groups of up to `MAX_ENSEMBLE`. `progress(done, total)` counts
/// steps over all runs. A failing run stops the call: the error carries its index.
pub fn run_many(
    models: &[&Model],
    full_field: bool,
    progress: Progress,
) -> std::result::Result<Vec<RunOutput>, MemberError> {
    let total: usize = models.iter().map(|m| m.n_steps).sum();
    let mut outputs: Vec<Option<RunOutput>> = (0..models.len()).map(|_| None).collect();
    let mut offset = 0;
    for g in groups(models, MAX_ENSEMBLE) {
        let members: Vec<&Model> = g.iter().map(|&i| models[i]).collect();
        let steps: usize = members.iter().map(|m| m.n_steps).sum();
        let outs = run_ensemble(&members, full_field, &mut |done, _| progress(offset + done, total))
            .map_err(|(m, e)| (g[m], e))?;
        for (i, o) in g.iter().zip(outs) {
            outputs[*i] = Some(o);
        }
        offset += steps;
    }
    Ok(outputs.into_iter().map(|o| o.expect("every run belongs to a group")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::stepper::run;
    use crate::spec::{ModelSpec, TrackPreset};

    /// The 30 m test deck under a ballasted track (the seed's track values), carrying `vehicle`.
    fn ballasted(vehicle: &str, max_train_length_m: Option<f64>) -> ModelSpec {
        let mut s = crate::testing::bare_deck_spec(vehicle, "hertz", 0.02, 0.0);
        let t = &mut s.track;
        t.preset = TrackPreset::Ballasted;
        (t.rail_E_Pa, t.rail_I_m4, t.rail_mass_per_length_kg_per_m) = (2.059e11, 6.434e-5, 121.28);
        (t.pad_stiffness_N_per_m, t.pad_damping_Ns_per_m, t.sleeper_mass_kg) = (6.5e7, 7.5e4, 251.0);
        (t.ballast_stiffness_N_per_m, t.ballast_damping_Ns_per_m, t.ballast_mass_kg) = (137.75e6, 5.88e4, 531.4);
        (t.subballast_stiffness_N_per_m, t.subballast_damping_Ns_per_m) = (77.5e6, 3.115e4);
        t.max_train_length_m = max_train_length_m;
        s.validate().unwrap();
        s
    }
    const SPRUNG: &str = r#"{"type": "sprung_mass", "mass_kg": 5750, "stiffness_N_per_m": 1.595e6, "damping_Ns_per_m": 2e4, "wheel_mass_kg": 700, "length_m": 0}"#;
    /// Two axles 17.5 m apart: a train 17.5 m longer than the sprung mass.
    const FORCES: &str =
        r#"{"type": "moving_force", "axle_loads_N": [1e5, 1e5], "axle_offsets_m": [0.0, 17.5], "length_m": 17.5}"#;

    #[test]
    fn trains_up_to_the_declared_length_share_one_infrastructure() {
        // Without a declared maximum, the track covers each train's own length: the two
        // trains get different meshes (different DOF counts) and two groups.
        let own: Vec<Model> = [SPRUNG, FORCES].iter().map(|v| Model::build(ballasted(v, None)).unwrap()).collect();
        assert_ne!(own[0].n_dof(), own[1].n_dof());
        assert_eq!(groups(&own.iter().collect::<Vec<_>>(), MAX_ENSEMBLE).len(), 2);
        // Laid for 20 m trains, both share one mesh, one fingerprint and so one group: one
        // factorization of K̂_I (the ensemble's), stepped in lockstep.
        let laid: Vec<Model> =
            [SPRUNG, FORCES].iter().map(|v| Model::build(ballasted(v, Some(20.0))).unwrap()).collect();
        assert_eq!(laid[0].n_dof(), laid[1].n_dof());
        assert!(InfraFingerprint::of(&laid[0]) == InfraFingerprint::of(&laid[1]));
        let refs: Vec<&Model> = laid.iter().collect();
        assert_eq!(groups(&refs, MAX_ENSEMBLE), vec![vec![0, 1]]);
        let many = run_many(&refs, true, &mut |_, _| true).unwrap();
        for (m, a) in laid.iter().zip(&many) {
            assert_eq!(a.info.ensemble_size, 2);
            // Each member's histories equal, bit for bit, its run alone (tolerance zero).
            let b = run(m, true, &mut |_, _| true).unwrap();
            let (ra, rb) = (&a.records, &b.records);
            for (name, x, y) in [
                ("F", &ra.contact_force, &rb.contact_force),
                ("u", &ra.full_u, &rb.full_u),
                ("z", &ra.z, &rb.z),
                ("M", &ra.section_moment, &rb.section_moment),
            ] {
                assert!(x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()), "{name}");
            }
        }
        // A train longer than the declared length is refused, naming the field.
        let long = ballasted(FORCES, None);
        let mut s = long.clone();
        s.track.max_train_length_m = Some(10.0);
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("track.max_train_length_m = 10") && e.contains("17.5 m"), "{e}");
    }
}
