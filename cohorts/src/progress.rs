//! What a caller sees of a pass over a cohort's subjects ([`Progress`]: a progress bar).

/// Receives the progress of a pass; the subjects are solved in parallel, so it is shared.
pub trait Progress: Sync {
    /// The pass begins: `todo` of `total` subjects are to be solved.
    fn begin(&self, todo: usize, total: usize);
    /// A subject is done.
    fn step(&self);
    /// A line to show (a subject that failed).
    fn line(&self, line: &str);
    /// The pass is over.
    fn end(&self);
}
