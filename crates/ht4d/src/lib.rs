// SPDX-License-Identifier: MIT OR Apache-2.0
//! 4D Hough-transform blinker tracker of UVDAR (reference and production engines)
