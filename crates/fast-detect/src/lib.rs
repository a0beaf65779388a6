// SPDX-License-Identifier: MIT OR Apache-2.0
//! FAST-like UV bright-spot detector, bit-exact to the UVDAR reference
