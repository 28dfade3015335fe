//! Discrete element method engine: spheres, contact laws, walls, neighbour search,
//! integration. Knows nothing about coating, recording or adhesion.

pub mod contact_state;
pub mod error;
pub mod frame;
pub mod impact;
pub mod integrate;
pub mod kernel;
pub mod lane;
pub mod law;
pub mod material;
pub mod narrow;
pub mod neighbors;
pub mod preset;
pub mod simd;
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
