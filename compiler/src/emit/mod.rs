pub mod tape_code;
