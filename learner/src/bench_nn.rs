//! The network benchmark behind `lnt bench nn` (being written).
