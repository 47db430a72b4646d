//! What crosses the file system: model configs (`config`), lab datasets (`lab`), LS-DYNA
//! keyword cards (`keyword`), and files written atomically and plotted (`files`).

pub mod config;
pub mod files;
pub mod keyword;
pub mod lab;
