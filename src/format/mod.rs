//! Files: the Matrix Market reader and writer, the bundle (the matrices of
//! the index-2 DAE with their manifest), gain files and atomic output. The bottom layer:
//! it depends on nothing else of the crate but [`crate::error`] and
//! [`crate::algebra::sparse`].

pub mod atomic;
pub mod bundle;
pub mod gain;
pub mod mtx;
