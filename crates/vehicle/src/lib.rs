#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
// Wheel loops index several parallel per-wheel arrays (ground, forces, positions) by the
// wheel number, which reads closer to the equations than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod aero;
pub mod driver;
pub mod error;
pub mod fleet;
mod kernels;
pub mod model;
pub mod road;
pub mod spatial;
pub mod spec;
pub mod vertical;

pub use aero::{BodyLoads, VehicleAero};
pub use driver::{DriverSpec, SteeringMode};
pub use error::Error;
pub use fleet::{
    ContactInput, ContactOutput, Fleet, FleetInputs, FleetOutputs, FleetSpec, IntegrationSpec,
    VehicleEntry, VehicleOutput, VehicleWindInput, VehicleWindSpec,
};
pub use model::{
    ComfortAccelerations, StepExcitation, VehicleModel, VehicleResponse, WheelGround, GRAVITY,
    WHEELS,
};
pub use road::{RoadClass, RoadSpec, RoadTrack, RoughnessConvention};
pub use spatial::SpatialVehicle;
pub use spec::{ModelKind, VehicleSpec};
pub use vertical::VerticalFullCar;
