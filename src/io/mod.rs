//! What crosses the file system: model configs (`config`), lab datasets (`lab`), LS-DYNA
//! keyword cards (`keyword`) and run outputs (`output`).

pub mod config;
pub mod keyword;
pub mod lab;
pub mod output;
