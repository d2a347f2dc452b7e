/* QEMU's mps2-an386 (the AN386 FPGA image: a Cortex-M4 on the MPS2 board),
 * as QEMU models it in hw/arm/mps2.c (the same map as mps2-an385):
 *   0x0000_0000 .. 0x003f_ffff  ZBT SSRAM1, 4 MB: the code ("flash")
 *   0x2000_0000 .. 0x203f_ffff  ZBT SSRAM2 and 3, 4 MB: data and stack
 * QEMU loads the ELF's sections where they are linked and boots from the
 * vector table at 0. A real flight controller has far less: the image's
 * flash and RAM figures are in docs/benchmarks.md. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
