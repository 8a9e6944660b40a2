/* STM32F407IG (RoboMaster development board C): 1 MiB flash, 128 KiB SRAM
   (SRAM1 112 KiB + SRAM2 16 KiB, contiguous at 0x2000_0000) and 64 KiB CCM
   data RAM (CPU-only: no DMA, so DMA buffers must stay in RAM). */
MEMORY
{
  /* the last 128 KiB sector (11, 0x080E_0000) holds the calibration record */
  FLASH : ORIGIN = 0x08000000, LENGTH = 896K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
  CCMRAM : ORIGIN = 0x10000000, LENGTH = 64K
}
