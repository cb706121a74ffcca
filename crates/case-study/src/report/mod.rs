//! The studies beyond the paper, on the same plant and path, in one report: baselines, ablation,
//! residual against (h, s), measurement noise, a second vehicle, the thrusters.
//!
//! [`studies`] runs them ([`run_studies`]), [`identifiability`](mod@identifiability) holds the regressor-excitation
//! maths, [`markdown`](mod@markdown) renders the report and the grid figure, [`html`](mod@html) the
//! report as a self-contained page with its figures inline.

pub mod html;
pub mod identifiability;
pub mod markdown;
pub mod row;
pub mod sensors;
pub mod studies;
pub mod thrusters;

pub use html::report_html;
pub use identifiability::{Identifiability, identifiability};
pub use markdown::{grid_figure, markdown};
pub use row::Row;
pub use studies::{GridCell, Studies, run_studies, run_studies_with};
pub use thrusters::{ThrusterRow, ThrusterStudy, thruster_study};
