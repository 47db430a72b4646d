//! Laboratory tests run on the engine: the platen driver they share (`loading`), the
//! Brazilian disc (`brazil`) with its failure classification (`failure`) and the field check
//! of its elastic stress (`field`), and unconfined compression (`ucs`); `crate::measure` names
//! what they measure.

pub mod brazil;
pub mod failure;
pub mod field;
pub mod loading;
pub mod ucs;
