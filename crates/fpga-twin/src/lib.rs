// SPDX-License-Identifier: MIT OR Apache-2.0
//! Software twin of the UVDAR FPGA design (development and tests only)
