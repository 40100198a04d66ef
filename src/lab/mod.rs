//! The measurement lab, beside the core and behind the cargo feature `lab` (on by default;
//! the `penumbra` binary needs it): the paper's comparison of candidate-selection methods
//! (`stats`), the analytic-against-sampled comparison with its report, plots and HTML
//! (`report`), and the stiff and extreme cases with their independent answers
//! (`stability`). Everything here drives the core's one pipeline (`render::shadow_pass_with`
//! and the timing harness `render::timing`); nothing in the core depends on it. A library
//! user who wants only the renderer builds with `default-features = false`.

pub mod report;
pub mod stability;
pub mod stats;
