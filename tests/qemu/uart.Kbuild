# SPDX-License-Identifier: GPL-2.0
# Debian's armmp kernel has no Cadence UART driver (qemu-lab.md section 5): build
# linux-source-6.1's xilinx_uartps.c out of tree, with its console.
obj-m := xilinx_uartps.o
ccflags-y := -DCONFIG_SERIAL_XILINX_PS_UART_CONSOLE
