pub mod optw;
