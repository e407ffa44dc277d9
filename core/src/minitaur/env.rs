//! The `minitaur` environment (filled in by the next commit).
