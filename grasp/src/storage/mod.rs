//! Storage: the `.ppc` candidate store ([`store`]) and NumPy arrays ([`npy`]).

pub(crate) mod npy;
pub(crate) mod store;
