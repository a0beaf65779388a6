// SPDX-License-Identifier: GPL-2.0
/*
 * semihost - end a QEMU guest with an exit status the host sees.
 *
 *   semihost exit CODE
 *
 * Issues the Arm semihosting call SYS_EXIT_EXTENDED (0x20) with reason
 * ADP_Stopped_ApplicationExit (0x20026); QEMU, started with
 * -semihosting-config enable=on,target=native,userspace=on, exits with CODE.
 * A32 code uses "svc 0x123456" as the semihosting trap, hence -marm.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void sys_exit_extended(unsigned long code)
{
	unsigned long block[2] = { 0x20026, code };
	/* Bound to r0/r1 only here, after every function call that could clobber them. */
	register unsigned long r0 asm("r0") = 0x20;
	register unsigned long *r1 asm("r1") = block;

	asm volatile("svc 0x123456" : "+r"(r0) : "r"(r1) : "memory");
}

int main(int argc, char **argv)
{
	if (argc != 3 || strcmp(argv[1], "exit")) {
		fprintf(stderr, "usage: semihost exit CODE\n");
		return 2;
	}
	sys_exit_extended(strtoul(argv[2], NULL, 0));
	fprintf(stderr, "semihost: the call returned; is semihosting enabled?\n");
	return 1;
}
