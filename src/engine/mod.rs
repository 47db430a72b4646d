//! The time-stepping engine: the specimen (`packing`, `particles`, `bonds`), the force laws
//! (`laws`) and where they act (`contacts`, `platens`), and the explicit step (`world`,
//! `block_pass`, `integrate`, `stability`, `grid`).

pub mod block_pass;
pub mod bonds;
pub mod contacts;
pub mod grid;
pub mod integrate;
pub mod laws;
pub mod packing;
pub mod particles;
pub mod platens;
pub mod stability;
pub mod world;
