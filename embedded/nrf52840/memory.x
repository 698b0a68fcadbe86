/* The Arduino Nano 33 BLE's nRF52840: the Arduino bootloader keeps the
   first 64 KiB of flash (bossac writes the image at offset 0x10000); all
   256 KiB of RAM. */
MEMORY
{
  FLASH : ORIGIN = 0x00010000, LENGTH = 1024K - 64K
  RAM : ORIGIN = 0x20000000, LENGTH = 256K
}
