# SPDX-License-Identifier: MIT OR Apache-2.0
# U-Boot script for the DE10-Nano UVDAR image. Buildroot compiles it into boot.scr
# (BR2_PACKAGE_HOST_UBOOT_TOOLS_BOOT_SCRIPT); U-Boot's distro boot finds it on the bootable
# FAT partition. Partitions (genimage.cfg): 1 preloader (0xA2), 2 boot (FAT), 3 root, 4 data.
#
# Order matters: the FPGA is configured and the bridges enabled before Linux starts, so the
# kernel's bridge drivers (bridge-enable = <1> in the device tree) find them up, and nothing
# touches a bridge while the FPGA is unconfigured (that hangs the bus).

setenv uvdar_part 2
setenv uvdar_rbf uvdar.rbf
# The Linux DTB by name: U-Boot's own default (socfpga_cyclone5_de10_nano.dtb) is another file.
setenv uvdar_fdt socfpga_cyclone5_de10nano_uvdar.dtb
# Load addresses chosen apart: kernel at 16 MiB, DTB at 48 MiB, bitstream at 64 MiB.
setenv uvdar_kaddr 0x01000000
setenv uvdar_faddr 0x03000000
setenv uvdar_raddr 0x04000000

if load mmc 0:${uvdar_part} ${uvdar_raddr} ${uvdar_rbf}; then
	if fpga load 0 ${uvdar_raddr} ${filesize}; then
		bridge enable
		setenv uvdar_fpga loaded
	else
		echo "uvdar: fpga load of ${uvdar_rbf} failed; bridges stay disabled"
		setenv uvdar_fpga failed
	fi
else
	echo "uvdar: no ${uvdar_rbf} on mmc 0:${uvdar_part}; FPGA unconfigured, bridges disabled"
	setenv uvdar_fpga missing
fi

load mmc 0:${uvdar_part} ${uvdar_kaddr} zImage
load mmc 0:${uvdar_part} ${uvdar_faddr} ${uvdar_fdt}
# uvdar.fpga= lets `uvdar-hps status` and the logs say why no FPGA answers.
setenv bootargs console=ttyS0,115200 root=/dev/mmcblk0p3 rootfstype=ext4 rootwait rw uvdar.fpga=${uvdar_fpga}
bootz ${uvdar_kaddr} - ${uvdar_faddr}
