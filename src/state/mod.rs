//! The world's state as bytes: the canonical encoding and its BLAKE3 hash (`hash.rs`), and
//! the versioned checkpoint (with the protocol issue). Both read the world only at step
//! boundaries and cover everything that shapes its future.

pub mod checkpoint;
pub mod hash;

pub use hash::{StateHash, state_bytes, state_hash};
