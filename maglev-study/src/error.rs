//! What can go wrong with a study, by whose it is: the study's design or options, one of its
//! runs, or the files of its folder. Every message names the file, the field or run, and the
//! reason.

/// Why a study (or its merge, or the scenario of one of its runs) could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The study, its design or the options it is run with ask for what cannot be (a shard
    /// that does not exist, too large a design, too many threads, no run of that index).
    #[error("{0}")]
    Design(String),
    /// One run of the study could not be set up or run (the message names the study file, the
    /// run and, where one is to blame, the parameter and its value).
    #[error("{message}")]
    Run {
        /// The run's index in the design.
        run: u64,
        /// What went wrong.
        message: String,
    },
    /// One run's scenario is not one that can be simulated (a combination of values that are
    /// each valid alone, a vehicle its magnets cannot lift): the study records it as a row of
    /// status `invalid` and goes on.
    #[error("{message}")]
    InvalidRun {
        /// The run's index in the design.
        run: u64,
        /// Why, naming the study file, the run and the values to blame.
        message: String,
    },
    /// A file of the study's folder (`study.json`, the journal, the results, the timings, a
    /// series, a shard's folder) could not be read or written, or holds what it must not.
    #[error("{0}")]
    Files(String),
}
