//! The rapier model (filled in by the next commit).
