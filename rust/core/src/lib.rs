//! granstab-core: the physics of frictional disks in a Lees-Edwards box
//! (see docs/physics.md): contact laws, persistent contacts with tangential history,
//! forces and torques, velocity Verlet / damped / FIRE 2.0 integrators, and
//! the exact sparse stability matrix, its sparse LU and (for symmetric
//! frictionless Hessians) sparse Cholesky (faer). No Python
//! in here.
//!
//! Flow: [`model::ModelSpec`] + [`state::State`] -> [`model::build`] ->
//! `Box<dyn` [`model::DynSystem`]`>` (a monomorphized [`system::System`]) ->
//! forces, matrices, dynamics.

pub mod contacts;
pub mod error;
pub mod fire;
pub mod geometry;
pub mod integrate;
pub mod jacobian;
pub mod laws;
pub mod model;
pub mod neighbors;
pub mod observables;
pub mod sparse_cholesky;
pub mod sparse_lu;
pub mod state;
pub mod system;

pub use error::{CoreError, Result};
pub use fire::{FireParams, FireState};
pub use geometry::LeBox;
pub use integrate::{Damping, RelaxReport};
pub use jacobian::{Csr, Linearization, Order};
pub use laws::{NormalKind, TangentialKind, TangentialStiffnessKind};
pub use model::{build, frictional, law_names, DynSystem, ModelSpec};
pub use sparse_cholesky::{Factorization, SparseCholesky};
pub use sparse_lu::{Ordering, SparseLu};
pub use state::State;
pub use system::{Options, System};
