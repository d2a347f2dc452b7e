//! `quadcart.Vehicle` and its read-only parts `Rotor` and `Cart`.
//!
//! A `Vehicle` wraps a validated [`quadcart_core::Vehicle`]: it comes from the
//! preset, a TOML file or a dict in the TOML schema (`docs/vehicle.md`), and is
//! immutable. Every array property returns a new numpy array.

use std::path::PathBuf;

use nalgebra::{Matrix3, Vector3};
use pyo3::prelude::*;
use quadcart_core::Vehicle;
use quadcart_core::cart::Cart;
use quadcart_core::vehicle::{Rotor, VehicleConfig};

use crate::arrays::{NdArray, check_finite, named, to_array};
use crate::dicts::{from_dict, to_dict};
use crate::errors::ResultExt;

fn vector<'py>(py: Python<'py>, v: &Vector3<f64>) -> PyResult<NdArray<'py>> {
    to_array(py, &[3], v.iter().copied().collect())
}

fn matrix<'py>(py: Python<'py>, m: &Matrix3<f64>) -> PyResult<NdArray<'py>> {
    let rows: Vec<f64> = (0..3)
        .flat_map(|i| (0..3).map(move |j| m[(i, j)]))
        .collect();
    to_array(py, &[3, 3], rows)
}

/// A quadrotor with an optional cart on a ring, validated at construction.
#[pyclass(module = "quadcart", name = "Vehicle", frozen)]
pub struct PyVehicle {
    inner: Vehicle,
}

impl PyVehicle {
    /// The validated core vehicle.
    pub(crate) fn inner(&self) -> &Vehicle {
        &self.inner
    }

    /// A Python vehicle of a validated core vehicle (one a Rust function built).
    pub(crate) fn from_inner(inner: Vehicle) -> Self {
        Self { inner }
    }
}

#[pymethods]
impl PyVehicle {
    /// The Prometheus preset (the thesis vehicle, same as `examples/prometheus.toml`).
    #[staticmethod]
    fn prometheus() -> Self {
        Self {
            inner: Vehicle::prometheus(),
        }
    }

    /// Loads and validates a vehicle TOML file.
    #[staticmethod]
    fn from_toml(
        #[pyo3(from_py_with = crate::scalars::path::path)] path: PathBuf,
    ) -> PyResult<Self> {
        let inner = Vehicle::from_toml_file(&path).py()?;
        Ok(Self { inner })
    }

    /// Validates a vehicle given as a dict in the TOML schema:
    /// `{"body": {...}, "rotor": [{...}, ...], "cart": {...}}`.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let config: VehicleConfig = from_dict("d", "vehicle", d)?;
        let inner = Vehicle::try_from(&config).py()?;
        Ok(Self { inner })
    }

    /// The vehicle as a dict in the TOML schema (arrays as lists); `from_dict`
    /// accepts it back.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_dict(py, &VehicleConfig::from(&self.inner))
    }

    /// Total mass, body plus cart, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.total_mass()
    }

    /// Combined centre of mass with the cart at angle 0, body frame, m.
    #[getter]
    fn centre_of_mass<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        vector(py, &self.inner.mass_properties(0.0).centre_of_mass)
    }

    /// Inertia about the combined centre of mass with the cart at angle 0, body axes, kg m².
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        matrix(py, &self.inner.mass_properties(0.0).inertia)
    }

    /// Mass of the body without the cart, kg.
    #[getter]
    fn body_mass(&self) -> f64 {
        self.inner.body().mass
    }

    /// The body's own centre of mass, body frame, m.
    #[getter]
    fn body_centre_of_mass<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        vector(py, &self.inner.body().centre_of_mass)
    }

    /// Inertia of the body without the cart about its own centre of mass, kg m².
    #[getter]
    fn body_inertia<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        matrix(py, &self.inner.body().inertia)
    }

    /// The four rotors, in order.
    #[getter]
    fn rotors(&self) -> Vec<PyRotor> {
        self.inner
            .rotors()
            .iter()
            .map(|r| PyRotor { inner: *r })
            .collect()
    }

    /// The cart, or `None`.
    #[getter]
    fn cart(&self) -> Option<PyCart> {
        self.inner.cart().map(|c| PyCart { inner: *c })
    }

    /// `MassProperties(mass, centre_of_mass, inertia)` of the whole vehicle
    /// with the cart at `cart_angle` (rad): kg, body-frame m (thesis 2.32),
    /// kg m² about that centre of mass.
    #[pyo3(signature = (cart_angle = 0.0))]
    fn mass_properties<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::scalars::real::cart_angle)] cart_angle: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        check_finite("cart_angle", cart_angle)?;
        let mp = self.inner.mass_properties(cart_angle);
        named(
            py,
            "MassProperties",
            (
                mp.mass,
                vector(py, &mp.centre_of_mass)?,
                matrix(py, &mp.inertia)?,
            ),
        )
    }

    fn __repr__(&self) -> String {
        let cart = match self.inner.cart() {
            Some(c) => format!("{} kg on a {} m ring", c.mass, c.radius),
            None => "None".to_owned(),
        };
        format!(
            "Vehicle(mass={} kg, body_mass={} kg, rotors={}, cart={cart})",
            self.inner.total_mass(),
            self.inner.body().mass,
            self.inner.rotors().len()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyVehicle>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    // `__eq__` without `__hash__` makes the class unhashable, as Python does.
}

/// One rotor (read-only): thrust `max_thrust u²` along `axis`, reaction torque
/// `direction max_torque u²` along `axis`, first-order lag `time_constant`.
#[pyclass(module = "quadcart", name = "Rotor", frozen)]
pub struct PyRotor {
    inner: Rotor,
}

#[pymethods]
impl PyRotor {
    /// Hub position in the body frame, m.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        vector(py, &self.inner.position)
    }

    /// Unit thrust direction in the body frame.
    #[getter]
    fn axis<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        vector(py, &self.inner.axis)
    }

    /// `1.0` or `-1.0`: sign of the reaction torque along `axis`.
    #[getter]
    fn direction(&self) -> f64 {
        self.inner.direction
    }

    /// Thrust at full speed, N.
    #[getter]
    fn max_thrust(&self) -> f64 {
        self.inner.max_thrust
    }

    /// Reaction torque at full speed, N m.
    #[getter]
    fn max_torque(&self) -> f64 {
        self.inner.max_torque
    }

    /// Motor time constant, s.
    #[getter]
    fn time_constant(&self) -> f64 {
        self.inner.time_constant
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "Rotor(position=[{}, {}, {}], axis=[{}, {}, {}], direction={}, max_thrust={}, max_torque={}, time_constant={})",
            r.position.x,
            r.position.y,
            r.position.z,
            r.axis.x,
            r.axis.y,
            r.axis.z,
            r.direction,
            r.max_thrust,
            r.max_torque,
            r.time_constant
        )
    }
}

/// The cart on its ring (read-only): at angle `γ` its centre of mass is
/// `ring_centre + radius (cos γ a₁ + sin γ a₂)` with `ring_axes = [a₁, a₂]`.
#[pyclass(module = "quadcart", name = "Cart", frozen)]
pub struct PyCart {
    inner: Cart,
}

#[pymethods]
impl PyCart {
    /// Cart mass, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }

    /// Inertia about the cart's own centre of mass at angle 0, kg m² (zeros: point mass).
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        matrix(py, &self.inner.inertia)
    }

    /// Centre of the ring in the body frame, m.
    #[getter]
    fn ring_centre<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        vector(py, &self.inner.ring_centre)
    }

    /// The orthonormal pair spanning the ring's plane, shape (2, 3).
    #[getter]
    fn ring_axes<'py>(&self, py: Python<'py>) -> PyResult<NdArray<'py>> {
        let [a, b] = &self.inner.ring_axes;
        to_array(py, &[2, 3], a.iter().chain(b.iter()).copied().collect())
    }

    /// Ring radius, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }

    /// Cart position (its centre of mass) at `angle` (rad), body frame, m.
    fn position<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::scalars::real::angle)] angle: f64,
    ) -> PyResult<NdArray<'py>> {
        check_finite("angle", angle)?;
        vector(py, &self.inner.position(angle))
    }

    fn __repr__(&self) -> String {
        let c = &self.inner;
        format!(
            "Cart(mass={}, radius={}, ring_centre=[{}, {}, {}])",
            c.mass, c.radius, c.ring_centre.x, c.ring_centre.y, c.ring_centre.z
        )
    }
}

/// Adds the vehicle classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVehicle>()?;
    m.add_class::<PyRotor>()?;
    m.add_class::<PyCart>()?;
    Ok(())
}
