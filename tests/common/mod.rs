#![allow(dead_code)]
pub mod external;
pub mod radi_run;
pub mod solve;
