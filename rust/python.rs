//! pyo3 bindings: convert and call, nothing else. The GIL is released while stepping; the
//! loop re-acquires it briefly to check for Ctrl-C and report progress; panics are caught and
//! raised as RuntimeError so they never cross into Python.
use std::panic::{catch_unwind, AssertUnwindSafe};

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::TtbiError;
use crate::stepper::RunOutput;

fn to_py_err(e: TtbiError) -> PyErr {
    match e {
        TtbiError::InvalidInput(m) => PyValueError::new_err(m),
        TtbiError::Interrupted(m) => PyKeyboardInterrupt::new_err(m),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

fn mat<'py>(py: Python<'py>, v: Vec<f64>, rows: usize, cols: usize) -> PyResult<Bound<'py, PyAny>> {
    let a = Array2::from_shape_vec((rows, cols), v).map_err(|e| PyRuntimeError::new_err(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py).into_any())
}

/// Run `job` with the GIL released, a progress callback that re-acquires it briefly (Ctrl-C
/// and the user's callable), and panics caught. The first Python error raised while stepping
/// stops the run and is returned as itself.
fn detached<T: Send>(py: Python<'_>, progress: Option<Py<PyAny>>, job: impl FnOnce(crate::stepper::Progress) -> T + Send) -> Result<T, PyErr> {
    let mut py_err: Option<PyErr> = None;
    let err_slot = &mut py_err;
    let result = py.detach(move || {
        catch_unwind(AssertUnwindSafe(|| {
            let mut cb = |step: usize, total: usize| -> bool {
                Python::attach(|py| {
                    if let Err(e) = py.check_signals() { *err_slot = Some(e); return false; }
                    if let Some(p) = &progress {
                        if let Err(e) = p.call1(py, (step, total)) { *err_slot = Some(e); return false; }
                    }
                    true
                })
            };
            job(&mut cb)
        }))
    });
    match result {
        Ok(v) => match py_err.take() { Some(e) => Err(e), None => Ok(v) },
        Err(panic) => {
            let msg = panic.downcast_ref::<String>().cloned().or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string())).unwrap_or_else(|| "unknown".into());
            Err(PyRuntimeError::new_err(format!("internal error in the ttbi core (please report): {msg}")))
        }
    }
}

/// Run a simulation. `spec_json`: the resolved model (see rust/spec.rs). `progress`: optional
/// callable(step, total) called about every 256 steps from the stepping thread.
#[pyfunction]
#[pyo3(signature = (spec_json, full_field=false, progress=None))]
fn simulate<'py>(py: Python<'py>, spec_json: String, full_field: bool, progress: Option<Py<PyAny>>) -> PyResult<Bound<'py, PyDict>> {
    let out = detached(py, progress, move |cb| crate::simulate_json(&spec_json, full_field, cb))?.map_err(to_py_err)?;
    output_dict(py, out, full_field)
}

/// Run many simulations, in lockstep ensembles where their effective infrastructure matrices
/// are identical (rust/ensemble.rs); returns one dict per spec, in order, each as `simulate`'s.
/// `progress(steps done, total)` counts the steps of all runs. An error names the spec index
/// ("case i: ...").
#[pyfunction]
#[pyo3(signature = (spec_jsons, full_field=false, progress=None))]
fn simulate_many<'py>(py: Python<'py>, spec_jsons: Vec<String>, full_field: bool, progress: Option<Py<PyAny>>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let outs = detached(py, progress, move |cb| crate::simulate_many_json(&spec_jsons, full_field, cb))?;
    let outs = outs.map_err(|(i, e)| match e {
        TtbiError::Interrupted(m) => to_py_err(TtbiError::Interrupted(m)),
        TtbiError::InvalidInput(m) => to_py_err(TtbiError::InvalidInput(format!("case {i}: {m}"))),
        other => PyRuntimeError::new_err(format!("case {i}: {other}")),
    })?;
    outs.into_iter().map(|o| output_dict(py, o, full_field)).collect()
}

fn output_dict<'py>(py: Python<'py>, out: RunOutput, full_field: bool) -> PyResult<Bound<'py, PyDict>> {
    let r = out.records;
    let n = r.n_rec;
    let nw = out.wheel_offsets.len();
    let ns = out.section_x.len();
    let nz = out.dof_names.len();
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, r.t))?;
    d.set_item("contact_force", mat(py, r.contact_force, n, nw)?)?;
    d.set_item("rail_displacement", mat(py, r.rail_displacement, n, nw)?)?;
    d.set_item("irregularity", mat(py, r.irregularity, n, nw)?)?;
    d.set_item("wheel_x", mat(py, r.wheel_x, n, nw)?)?;
    d.set_item("section_x", PyArray1::from_vec(py, out.section_x))?;
    d.set_item("section_displacement", mat(py, r.section_disp, n, ns)?)?;
    d.set_item("section_velocity", mat(py, r.section_vel, n, ns)?)?;
    d.set_item("section_acceleration", mat(py, r.section_acc, n, ns)?)?;
    d.set_item("section_moment", mat(py, r.section_moment, n, ns)?)?;
    d.set_item("section_shear", mat(py, r.section_shear, n, ns)?)?;
    d.set_item("vehicle_displacement", mat(py, r.z, n, nz)?)?;
    d.set_item("vehicle_velocity", mat(py, r.z_vel, n, nz)?)?;
    d.set_item("vehicle_acceleration", mat(py, r.z_acc, n, nz)?)?;
    d.set_item("vehicle_dof_names", out.dof_names)?;
    d.set_item("body_dofs", out.body_dofs)?;
    d.set_item("wheel_offsets", PyArray1::from_vec(py, out.wheel_offsets))?;
    d.set_item("static_contact_force", PyArray1::from_vec(py, out.static_contact_force))?;
    d.set_item("loss_of_contact_steps", PyArray1::from_vec(py, out.loss_of_contact_steps.into_iter().map(|x| x as i64).collect::<Vec<i64>>()))?;
    d.set_item("loss_of_contact_time_s", out.loss_of_contact_time_s)?;
    if full_field {
        let nd = out.info.n_dof;
        d.set_item("full_displacement", mat(py, r.full_u, n, nd)?)?;
        d.set_item("full_velocity", mat(py, r.full_v, n, nd)?)?;
    }
    let info = PyDict::new(py);
    let i = &out.info;
    info.set_item("n_dof", i.n_dof)?;
    info.set_item("n_steps", i.n_steps)?;
    info.set_item("factor_nnz", i.factor_nnz)?;
    info.set_item("columns_computed", i.columns_computed)?;
    info.set_item("columns_max_live", i.columns_max_live)?;
    info.set_item("newton_iterations_total", i.newton_iterations_total)?;
    info.set_item("newton_iterations_max", i.newton_iterations_max)?;
    info.set_item("setup_s", i.setup_s)?;
    info.set_item("stepping_s", i.stepping_s)?;
    info.set_item("ensemble_size", i.ensemble_size)?;
    d.set_item("info", info)?;
    Ok(d)
}

/// Model facts without running: DOF count, deck frequencies (rad/s), Rayleigh coefficients,
/// number of steps, static contact forces. Used by `ttbi show` and by the dt check.
#[pyfunction]
fn describe<'py>(py: Python<'py>, spec_json: String) -> PyResult<Bound<'py, PyDict>> {
    let res = py.detach(move || catch_unwind(AssertUnwindSafe(|| -> crate::Result<_> {
        let spec = crate::ModelSpec::from_json(&spec_json)?;
        let model = crate::Model::build(spec)?;
        let st = crate::statics::solve(&model)?;
        Ok((model.n_dof(), model.n_steps, model.infra.deck_omegas.clone(), model.infra.deck_rayleigh.clone(), model.infra.rail_rayleigh, st.f, model.layout.front_axle_x0, model.layout.sleepers.len()))
    })));
    let (n_dof, n_steps, om, ray, rail, f, x0, n_sl) = match res {
        Ok(r) => r.map_err(to_py_err)?,
        Err(_) => return Err(PyRuntimeError::new_err("internal error in the ttbi core (please report)")),
    };
    let d = PyDict::new(py);
    d.set_item("n_dof", n_dof)?;
    d.set_item("n_steps", n_steps)?;
    d.set_item("deck_omegas_rad_per_s", om)?;
    d.set_item("deck_rayleigh", ray)?;
    d.set_item("rail_rayleigh", rail)?;
    d.set_item("static_contact_force", f)?;
    d.set_item("front_axle_x0_m", x0)?;
    d.set_item("n_sleepers", n_sl)?;
    Ok(d)
}

/// Benchmark references on the model of `spec_json`: (seconds per solve with the stored
/// factor, seconds per step of the rebuild-and-refactor strategy). See rust/baseline.rs.
#[pyfunction]
#[pyo3(signature = (spec_json, solve_reps=2000, rebuild_steps=60))]
fn timing_references(py: Python<'_>, spec_json: String, solve_reps: usize, rebuild_steps: usize) -> PyResult<(f64, f64)> {
    let res = py.detach(move || catch_unwind(AssertUnwindSafe(|| -> crate::Result<(f64, f64)> {
        let model = crate::Model::build(crate::ModelSpec::from_json(&spec_json)?)?;
        Ok((crate::baseline::solve_seconds(&model, solve_reps), crate::baseline::rebuild_step_seconds(&model, rebuild_steps)))
    })));
    match res {
        Ok(r) => r.map_err(to_py_err),
        Err(_) => Err(PyRuntimeError::new_err("internal error in the ttbi core (please report)")),
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(timing_references, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
