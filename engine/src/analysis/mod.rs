//! Reading results folders back and answering questions with them:
//! `armsweep report` (figures and tables) and `armsweep match`
//! (actuator-bandwidth matching).

pub mod frontier;
pub mod plot;
pub mod report;
pub mod table;

pub use table::ResultsTable;
