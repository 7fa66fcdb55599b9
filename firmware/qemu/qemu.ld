/*
 * QEMU netduinoplus2 (STM32F405: 1 MB flash, 128 KB SRAM at 0x20000000 besides the CCM). The
 * image keeps to the Nucleo's limits, 512 KB and 128 KB, so that both builds fit both parts.
 */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x08000000, LENGTH = 512K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 128K
}
INCLUDE sections.ld
