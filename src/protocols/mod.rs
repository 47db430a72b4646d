//! Laboratory tests run on the engine: the Brazilian disc (`brazil`) and the field check of
//! its elastic stress (`field`), the failure classification of a disc (`failure`).

pub mod brazil;
pub mod failure;
pub mod field;
pub mod loading;
pub mod ucs;
