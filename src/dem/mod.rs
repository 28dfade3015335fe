//! Discrete element method engine: spheres, contact laws, walls, neighbour search,
//! integration. Knows nothing about coating, recording or adhesion.

pub(crate) mod contact_state;
pub mod error;
pub(crate) mod frame;
pub mod impact;
pub(crate) mod integrate;
pub(crate) mod kernel;
pub(crate) mod lane;
pub mod law;
pub mod material;
pub(crate) mod narrow;
pub mod neighbors;
pub mod preset;
pub(crate) mod simd;
pub mod state;
pub mod stress;
pub mod team;
pub mod timestep;
pub mod walls;
pub mod world;

pub use error::{Error, ParseError};
pub use law::{DampingRule, LawConfig, LawKind, TensilePolicy};
pub use material::Material;
pub use state::{Particles, Vec3};
pub use walls::{Wall, WallRole, WallShape};
pub use world::{FrameMotion, SimConfig, StepError, World};
