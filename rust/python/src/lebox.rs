//! The core's Lees-Edwards box for granstab.Box: minimum image, wrap with
//! image counts, and the strain reduction, each exactly as the core does it.

use granstab_core::LeBox;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::{rows, to_py, InvalidInput};

/// The metric of the box (side, strain), refused unless both are finite and the side positive.
fn box_metric(box_side: f64, gamma: f64) -> PyResult<granstab_core::geometry::Metric> {
    Ok(LeBox::checked(box_side, gamma).map_err(to_py)?.metric())
}

/// (n, 2) rows of a float64 array, all finite.
fn finite_rows(a: &PyReadonlyArray2<f64>, field: &str) -> PyResult<Vec<[f64; 2]>> {
    let r: Vec<[f64; 2]> = rows(a, field)?;
    if let Some(k) = r.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(InvalidInput::new_err(format!(
            "{field}: row {k} is {:?} (values must be finite)",
            r[k]
        )));
    }
    Ok(r)
}

fn xy_array(py: Python<'_>, v: Vec<[f64; 2]>) -> Bound<'_, PyArray2<f64>> {
    let n = v.len();
    Array2::from_shape_vec((n, 2), v.into_iter().flatten().collect())
        .expect("shape matches")
        .into_pyarray(py)
}

/// Minimum images of the differences d (n, 2) in the box (side, strain), as the core computes them.
#[pyfunction]
pub(crate) fn min_image<'py>(
    py: Python<'py>,
    d: PyReadonlyArray2<f64>,
    box_side: f64,
    gamma: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = box_metric(box_side, gamma)?;
    let out = finite_rows(&d, "d")?
        .into_iter()
        .map(|[dx, dy]| {
            let (x, y, _) = m.min_image(dx, dy);
            [x, y]
        })
        .collect();
    Ok(xy_array(py, out))
}

/// Wrapped positions and their image counts.
type Wrapped<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>);

/// Positions (n, 2) wrapped into [0, L)^2 and their image counts (n, 2), int64:
/// positions = wrapped + nx (L, 0) + ny (g L, L), g = reduced_gamma(gamma).
#[pyfunction]
pub(crate) fn wrap<'py>(
    py: Python<'py>,
    positions: PyReadonlyArray2<f64>,
    box_side: f64,
    gamma: f64,
) -> PyResult<Wrapped<'py>> {
    let m = box_metric(box_side, gamma)?;
    let xy = finite_rows(&positions, "positions")?;
    let n = xy.len();
    let (mut wrapped, mut images) = (Vec::with_capacity(n), Vec::with_capacity(2 * n));
    for [x, y] in xy {
        let (w, img) = m.wrap(x, y);
        wrapped.push(w);
        images.extend(img.map(|k| k as i64));
    }
    let images = Array2::from_shape_vec((n, 2), images).expect("shape matches");
    Ok((xy_array(py, wrapped), images.into_pyarray(py)))
}

/// The inverse of `wrap`: wrapped (n, 2) + image counts (n, 2) -> positions.
#[pyfunction]
pub(crate) fn unwrap<'py>(
    py: Python<'py>,
    wrapped: PyReadonlyArray2<f64>,
    images: PyReadonlyArray2<i64>,
    box_side: f64,
    gamma: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let m = box_metric(box_side, gamma)?;
    let w = finite_rows(&wrapped, "wrapped")?;
    let img = images.as_array();
    if img.shape() != [w.len(), 2] {
        return Err(InvalidInput::new_err(format!(
            "images: expected shape ({}, 2), got {:?}",
            w.len(),
            img.shape()
        )));
    }
    let out = w
        .into_iter()
        .zip(img.outer_iter())
        .map(|(p, k)| m.unwrap(p, [k[0] as f64, k[1] as f64]))
        .collect();
    Ok(xy_array(py, out))
}

/// gamma reduced modulo 1 into [-1/2, 1/2] (half away from zero: 0.5 -> -0.5).
#[pyfunction]
pub(crate) fn reduced_gamma(gamma: f64) -> PyResult<f64> {
    Ok(LeBox::checked(1.0, gamma).map_err(to_py)?.reduced_gamma())
}

/// Image counts (n, 2) as rows; the shape is checked.
pub(crate) fn image_rows(a: &PyReadonlyArray2<i64>, n: usize) -> PyResult<Vec<[i64; 2]>> {
    let a = a.as_array();
    if a.shape() != [n, 2] {
        return Err(InvalidInput::new_err(format!(
            "images: expected shape ({n}, 2), got {:?}",
            a.shape()
        )));
    }
    Ok(a.outer_iter().map(|k| [k[0], k[1]]).collect())
}

/// Image counts as an (n, 2) int64 array.
pub(crate) fn image_array<'py>(py: Python<'py>, images: &[[i64; 2]]) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = images.iter().flatten().copied().collect();
    Array2::from_shape_vec((images.len(), 2), flat)
        .expect("shape matches")
        .into_pyarray(py)
}
