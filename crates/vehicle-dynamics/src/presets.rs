//! The published vehicles, shipped inside the crate (`vehicles/*.ron`, read at compile time with
//! `include_str!`), so that a user of the crate from a registry has them without this repository.
//!
//! Every preset is a vehicle file with its source and every unit conversion written in it; the
//! same files are the repository's `fixtures/vehicles/`. The parameter sets and their sign
//! conventions are described in each file's header.
//!
//! ```
//! use vehicle_dynamics::{Vehicle, presets::Preset};
//!
//! let rov = Vehicle::bluerov2_heavy();
//! assert_eq!(rov.name(), "BlueROV2 Heavy (von Benzon et al. 2022)");
//! assert_eq!(rov.thrusters().map(|t| t.len()), Some(8));
//! // Every preset by name, e.g. to print a menu:
//! for p in Preset::ALL {
//!     println!("{:<32} {}", p.file_name(), p.vehicle().name());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{Vehicle, VehicleError};

/// One of the shipped vehicles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// BlueROV2 Heavy, von Benzon et al. (2022), with its eight T200 thrusters: the paper case
    /// study's plant in this project.
    BlueRov2HeavyVonBenzon2022,
    /// BlueROV2 Heavy, Wu (2018): a second identification of the same vehicle (damping differs by
    /// factors 2–10), with the same eight thrusters.
    BlueRov2HeavyWu2018,
    /// RexROV, Berg (2012): a work-class ROV with a full, coupled added-mass matrix; ideal 6-DOF
    /// actuation.
    RexRovBerg2012,
}

impl Preset {
    /// Every preset, in a fixed order.
    pub const ALL: [Self; 3] = [
        Self::BlueRov2HeavyVonBenzon2022,
        Self::BlueRov2HeavyWu2018,
        Self::RexRovBerg2012,
    ];

    /// The file's name (the same name as in the repository's `fixtures/vehicles/`).
    pub const fn file_name(self) -> &'static str {
        match self {
            Self::BlueRov2HeavyVonBenzon2022 => "bluerov2_heavy_vonbenzon2022.ron",
            Self::BlueRov2HeavyWu2018 => "bluerov2_heavy_wu2018.ron",
            Self::RexRovBerg2012 => "rexrov_berg2012.ron",
        }
    }

    /// The vehicle file's text (RON), e.g. to start a file of your own from it.
    pub const fn ron_text(self) -> &'static str {
        match self {
            Self::BlueRov2HeavyVonBenzon2022 => {
                include_str!("../vehicles/bluerov2_heavy_vonbenzon2022.ron")
            }
            Self::BlueRov2HeavyWu2018 => include_str!("../vehicles/bluerov2_heavy_wu2018.ron"),
            Self::RexRovBerg2012 => include_str!("../vehicles/rexrov_berg2012.ron"),
        }
    }

    /// The short names, as the constructors call them: `bluerov2_heavy` is
    /// [`Vehicle::bluerov2_heavy`] (von Benzon 2022), `rexrov` is [`Vehicle::rexrov`].
    pub const ALIASES: [(&'static str, Self); 2] = [
        ("bluerov2_heavy", Self::BlueRov2HeavyVonBenzon2022),
        ("rexrov", Self::RexRovBerg2012),
    ];

    /// The preset whose [`file_name`](Self::file_name) is `name`, with or without `.ron`, or
    /// one of the [`ALIASES`](Self::ALIASES).
    ///
    /// # Errors
    /// [`VehicleError::UnknownPreset`] listing the presets there are.
    pub fn from_name(name: &str) -> Result<Self, VehicleError> {
        let stem = name.strip_suffix(".ron").unwrap_or(name);
        Self::ALL
            .into_iter()
            .find(|p| p.file_name().strip_suffix(".ron") == Some(stem))
            .or_else(|| {
                Self::ALIASES
                    .iter()
                    .find(|(alias, _)| *alias == stem)
                    .map(|(_, p)| *p)
            })
            .ok_or_else(|| VehicleError::UnknownPreset {
                name: name.to_owned(),
                known: format!(
                    "{} (or {})",
                    Self::ALL.map(Self::file_name).join(", "),
                    Self::ALIASES.map(|(a, _)| a).join(", ")
                ),
            })
    }

    /// Parses and validates the preset (its errors would name `vehicle-dynamics/vehicles/<file>`).
    ///
    /// # Errors
    /// None for a shipped file (the crate's tests parse every one); the `Result` is that of
    /// [`Vehicle::from_ron_str`].
    pub fn try_vehicle(self) -> Result<Vehicle, VehicleError> {
        Vehicle::from_ron_str(
            self.ron_text(),
            &format!("vehicle-dynamics/vehicles/{}", self.file_name()),
        )
    }

    /// The vehicle. Infallible in practice: every shipped file is parsed and validated by the
    /// crate's tests (`tests/files.rs`).
    #[allow(
        clippy::missing_panics_doc,
        reason = "the shipped files are tested valid"
    )]
    pub fn vehicle(self) -> Vehicle {
        match self.try_vehicle() {
            Ok(v) => v,
            Err(e) => {
                panic!("a shipped vehicle preset is invalid (a bug in vehicle-dynamics): {e}")
            }
        }
    }
}

impl Vehicle {
    /// The BlueROV2 Heavy of von Benzon et al. (2022) with its eight T200 thrusters
    /// ([`Preset::BlueRov2HeavyVonBenzon2022`]): the plant of this project's case study.
    pub fn bluerov2_heavy() -> Self {
        Preset::BlueRov2HeavyVonBenzon2022.vehicle()
    }

    /// The BlueROV2 Heavy of Wu (2018) ([`Preset::BlueRov2HeavyWu2018`]), the other
    /// identification of the same vehicle.
    pub fn bluerov2_heavy_wu2018() -> Self {
        Preset::BlueRov2HeavyWu2018.vehicle()
    }

    /// The RexROV of Berg (2012) ([`Preset::RexRovBerg2012`]), a work-class ROV with a full
    /// added-mass matrix.
    pub fn rexrov() -> Self {
        Preset::RexRovBerg2012.vehicle()
    }
}
