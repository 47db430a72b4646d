//! What crosses the file system: model configs (`config`), lab datasets (`lab`) and their
//! measured curves (`curve`), LS-DYNA keyword cards (`keyword`), and files written atomically
//! and plotted (`files`).

pub mod config;
pub mod curve;
pub mod files;
pub mod keyword;
pub mod lab;
