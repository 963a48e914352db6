//! granstab-core: the physics of frictional disks in a Lees-Edwards box
//! (see docs/physics.md): contact laws, persistent contacts with tangential history,
//! forces and torques, velocity Verlet / damped / FIRE 2.0 integrators, and
//! the exact sparse stability matrix, and its sparse LU (faer). No Python
//! in here.
//!
//! Flow: [`model::ModelSpec`] + [`state::State`] -> [`model::AnySystem`]
//! (a monomorphized [`system::System`]) -> forces, matrices, dynamics.

pub mod error;
pub mod geometry;
pub mod integrate;
pub mod jacobian;
pub mod laws;
pub mod model;
pub mod neighbors;
pub mod observables;
pub mod sparse_lu;
pub mod state;
pub mod system;

pub use error::{CoreError, Result};
pub use geometry::LeBox;
pub use integrate::{Damping, FireParams, RelaxReport};
pub use jacobian::{Csr, Order};
pub use model::{AnySystem, ModelSpec, NormalKind, StiffnessKind, TangentialKind};
pub use sparse_lu::{Ordering, SparseLu};
pub use state::State;
pub use system::{Options, System};
