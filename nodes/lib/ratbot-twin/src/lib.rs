//! The MuJoCo digital twin of the rat robot.
//!
//! - [`config`]: the `[twin]` table of the robot description (masses, servos, spine
//!   stiffness, contact), checked, each refusal naming its field;
//! - [`mjcf`]: the MJCF generated from the description (the kinematic model's lengths,
//!   CoM and joint limits; the spine as a hinge chain bent into a circular arc by a tendon);
//! - [`body`] (cargo feature `mujoco`): the MuJoCo body behind the simulation's step
//!   interface, `step(inputs, dt) -> SimOutput` like ratbot-sim's reduced model;
//! - [`closed_loop`] (feature `mujoco`): gait + spine + twin stepped together, the twin's
//!   counterpart of `ratbot_sim::closed_loop`.
//!
//! Without the `mujoco` feature [`open`] says how to get the library.

pub mod config;
pub mod mjcf;
pub mod urdf;

#[cfg(feature = "mujoco")]
pub mod body;
#[cfg(feature = "mujoco")]
pub mod closed_loop;

pub use config::{TwinConfig, TwinError};

/// Whether this build has the MuJoCo body.
pub const HAVE_MUJOCO: bool = cfg!(feature = "mujoco");

/// `Ok` when this build has the MuJoCo body, else the error that says how to get it.
pub fn open() -> Result<(), TwinError> {
    if HAVE_MUJOCO {
        Ok(())
    } else {
        Err(TwinError::NotBuilt)
    }
}
