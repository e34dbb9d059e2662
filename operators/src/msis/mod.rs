//! Mechanically scanned imaging sonar (MSIS): the wall filter chain of
//! 002_3bd69f195c20e491.txt.

pub mod chain;
