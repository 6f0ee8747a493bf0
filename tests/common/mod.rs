pub mod radi_run;
