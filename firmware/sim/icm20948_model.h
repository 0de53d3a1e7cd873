/*
 * Register-level model of an InvenSense ICM-20948 (accelerometer, gyroscope) with its AK09916
 * magnetometer, as seen on an I2C bus. Pure C, no simavr: the simavr harness (harness.c) and the
 * firmware's native unit tests drive it through the same byte-level calls.
 *
 * Modelled: WHO_AM_I (0xEA), REG_BANK_SEL (0x7F, banks 0..3), PWR_MGMT_1 (reset 0x41: asleep; bit 7
 * DEVICE_RESET), PWR_MGMT_2 (sensor disable bits), INT_PIN_CFG.BYPASS_EN with USER_CTRL.I2C_MST_EN
 * off (the AK09916 then answers at 0x0C), GYRO_CONFIG_1 / ACCEL_CONFIG full-scale bits (bank 2),
 * ACCEL_XOUT_H..GYRO_ZOUT_L (bank 0, 0x2D..0x38, big-endian, computed from the physical values with
 * the configured full scale, saturated to int16, zero while asleep or disabled), register
 * auto-increment. AK09916: WIA1/WIA2 (0x48/0x09), CNTL2 mode (0x31), CNTL3 soft reset (0x32),
 * ST1.DRDY (0x10), HXL..HZH (0x11..0x16, little-endian, 0.15 µT/LSB), ST2 (0x18, HOFL bit 3).
 * DRDY: with mag_manual = 0 (default) every read in a measurement mode finds a new sample; with
 * mag_manual = 1 only icm_model_mag_sample() makes one (DRDY = 1) and reading ST2 consumes it
 * (DRDY = 0), as on the chip. mag_hofl = 1 sets ST2.HOFL (magnetic overflow) on every sample.
 * ICM registers also record the DLPF bits written to GYRO_CONFIG_1 / ACCEL_CONFIG (not modelled).
 */
#ifndef NPULSE_ICM20948_MODEL_H
#define NPULSE_ICM20948_MODEL_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ICM_MODEL_AK_ADDR 0x0C

typedef struct icm_model {
  uint8_t addr;          /* 7-bit address of the ICM (0x68 or 0x69) */
  int present;           /* 0: nothing answers (NACK), e.g. IMU unplugged or hung */
  uint8_t regs[4][128];  /* user banks 0..3 (REG_BANK_SEL mirrored in every bank) */
  uint8_t ak[0x40];      /* AK09916 registers */
  double accel[3];       /* m/s^2 */
  double gyro[3];        /* rad/s */
  double mag[3];         /* µT */
  int mag_manual;        /* 1: DRDY only after icm_model_mag_sample(), cleared by reading ST2 */
  int mag_drdy;          /* a new sample is waiting (mag_manual) */
  int mag_hofl;          /* ST2.HOFL set */
  /* transaction state */
  uint8_t dev;           /* addressed device: 0 none, 1 ICM, 2 AK09916 */
  uint8_t reading;
  uint8_t reg;
  int index;             /* bytes written since the address */
  uint32_t transactions, reads, writes;
} icm_model_t;

void icm_model_init(icm_model_t *m, uint8_t addr7);
/* START (or repeated START) with SLA+R/W: returns 1 (ACK) when a modelled device is addressed. */
int icm_model_start(icm_model_t *m, uint8_t addr7, int read);
/* a byte written by the master to the addressed device: 1 = ACK */
int icm_model_write(icm_model_t *m, uint8_t byte);
/* a byte read by the master from the addressed device */
uint8_t icm_model_read(icm_model_t *m);
void icm_model_stop(icm_model_t *m);
/* mag_manual: the AK09916 finished a measurement (ST1.DRDY = 1 until ST2 is read) */
void icm_model_mag_sample(icm_model_t *m);

/* the current register value (for tests), bank 0..3 */
uint8_t icm_model_peek(const icm_model_t *m, int bank, uint8_t reg);

#ifdef __cplusplus
}
#endif
#endif
