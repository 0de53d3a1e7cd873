#include "icm20948_model.h"

#include <math.h>
#include <string.h>

/* bank 0 */
#define B0_WHO_AM_I 0x00
#define B0_USER_CTRL 0x03
#define B0_PWR_MGMT_1 0x06
#define B0_PWR_MGMT_2 0x07
#define B0_INT_PIN_CFG 0x0F
#define B0_ACCEL_XOUT_H 0x2D
#define B0_GYRO_ZOUT_L 0x38
/* bank 2 */
#define B2_GYRO_CONFIG_1 0x01
#define B2_ACCEL_CONFIG 0x14
#define REG_BANK_SEL 0x7F
/* AK09916 */
#define AK_WIA1 0x00
#define AK_WIA2 0x01
#define AK_ST1 0x10
#define AK_HXL 0x11
#define AK_ST2 0x18
#define AK_CNTL2 0x31
#define AK_CNTL3 0x32

static const double kG = 9.80665;
static const double kPi = 3.14159265358979323846;

static void reset_icm(icm_model_t *m) {
  memset(m->regs, 0, sizeof m->regs);
  m->regs[0][B0_WHO_AM_I] = 0xEA;
  m->regs[0][B0_PWR_MGMT_1] = 0x41; /* SLEEP, CLKSEL = 1 */
  m->regs[2][B2_GYRO_CONFIG_1] = 0x01;
  m->regs[2][B2_ACCEL_CONFIG] = 0x01;
}

static void reset_ak(icm_model_t *m) {
  memset(m->ak, 0, sizeof m->ak);
  m->ak[AK_WIA1] = 0x48;
  m->ak[AK_WIA2] = 0x09;
}

void icm_model_init(icm_model_t *m, uint8_t addr7) {
  memset(m, 0, sizeof *m);
  m->addr = addr7;
  m->present = 1;
  reset_icm(m);
  reset_ak(m);
}

static uint8_t bank(const icm_model_t *m) { return (uint8_t)((m->regs[0][REG_BANK_SEL] >> 4) & 3); }

static int16_t sat16(double v) {
  double r = floor(v + 0.5);
  if (r > 32767) return 32767;
  if (r < -32768) return -32768;
  return (int16_t)r;
}

static uint8_t data_reg(const icm_model_t *m, uint8_t reg) {
  int i = (reg - B0_ACCEL_XOUT_H) / 2; /* 0..2 accel, 3..5 gyro */
  uint8_t pm1 = m->regs[0][B0_PWR_MGMT_1], pm2 = m->regs[0][B0_PWR_MGMT_2];
  int16_t raw = 0;
  if (!(pm1 & 0x40)) {
    if (i < 3) {
      int fs = (m->regs[2][B2_ACCEL_CONFIG] >> 1) & 3; /* 2, 4, 8, 16 g */
      double lsb_per_g = 16384.0 / (1 << fs);
      if (!(pm2 & (0x20 >> i))) raw = sat16(m->accel[i] / kG * lsb_per_g);
    } else {
      int fs = (m->regs[2][B2_GYRO_CONFIG_1] >> 1) & 3; /* 250, 500, 1000, 2000 dps */
      double lsb_per_dps = 131.0 / (1 << fs);
      if (!(pm2 & (0x04 >> (i - 3)))) raw = sat16(m->gyro[i - 3] * 180.0 / kPi * lsb_per_dps);
    }
  }
  return (reg - B0_ACCEL_XOUT_H) % 2 == 0 ? (uint8_t)((uint16_t)raw >> 8) : (uint8_t)(raw & 0xFF);
}

static uint8_t ak_reg(const icm_model_t *m, uint8_t reg) {
  uint8_t mode = m->ak[AK_CNTL2] & 0x1F;
  if (reg == AK_ST1) return mode && (!m->mag_manual || m->mag_drdy) ? 0x01 : 0x00; /* DRDY */
  if (reg == AK_ST2) return m->mag_hofl ? 0x08 : 0x00;
  if (reg >= AK_HXL && reg < AK_HXL + 6) {
    int i = (reg - AK_HXL) / 2;
    int16_t raw = mode ? sat16(m->mag[i] / 0.15) : 0;
    return (reg - AK_HXL) % 2 == 0 ? (uint8_t)(raw & 0xFF) : (uint8_t)((uint16_t)raw >> 8);
  }
  if (reg < sizeof m->ak) return m->ak[reg];
  return 0;
}

int icm_model_start(icm_model_t *m, uint8_t addr7, int read) {
  m->dev = 0;
  if (!m->present) return 0;
  int bypass = (m->regs[0][B0_INT_PIN_CFG] & 0x02) && !(m->regs[0][B0_USER_CTRL] & 0x20);
  if (addr7 == m->addr)
    m->dev = 1;
  else if (addr7 == ICM_MODEL_AK_ADDR && bypass)
    m->dev = 2;
  else
    return 0;
  m->reading = read ? 1 : 0;
  m->index = 0;
  m->transactions++;
  return 1;
}

static void icm_write_reg(icm_model_t *m, uint8_t reg, uint8_t v) {
  if (reg == REG_BANK_SEL) {
    for (int b = 0; b < 4; ++b) m->regs[b][REG_BANK_SEL] = v & 0x30;
    return;
  }
  uint8_t b = bank(m);
  if (b == 0 && reg == B0_PWR_MGMT_1 && (v & 0x80)) { /* DEVICE_RESET */
    reset_icm(m);
    return;
  }
  if (b == 0 && (reg == B0_WHO_AM_I || (reg >= B0_ACCEL_XOUT_H && reg <= B0_GYRO_ZOUT_L))) return;
  m->regs[b][reg & 0x7F] = v;
}

int icm_model_write(icm_model_t *m, uint8_t byte) {
  if (!m->present || !m->dev) return 0;
  m->writes++;
  if (m->index++ == 0) {
    m->reg = byte;
    return 1;
  }
  if (m->dev == 1) {
    icm_write_reg(m, (uint8_t)(m->reg & 0x7F), byte);
  } else if (m->reg < sizeof m->ak) {
    if (m->reg == AK_CNTL3 && (byte & 1))
      reset_ak(m);
    else if (m->reg == AK_CNTL2)
      m->ak[AK_CNTL2] = byte & 0x1F;
  }
  m->reg++;
  return 1;
}

uint8_t icm_model_read(icm_model_t *m) {
  if (!m->present || !m->dev) return 0xFF;
  m->reads++;
  uint8_t v;
  if (m->dev == 1) {
    uint8_t r = (uint8_t)(m->reg & 0x7F);
    if (bank(m) == 0 && r >= B0_ACCEL_XOUT_H && r <= B0_GYRO_ZOUT_L)
      v = data_reg(m, r);
    else
      v = m->regs[bank(m)][r];
  } else {
    v = ak_reg(m, m->reg);
    if (m->reg == AK_ST2) m->mag_drdy = 0; /* reading ST2 ends the data read */
  }
  m->reg++;
  return v;
}

void icm_model_stop(icm_model_t *m) { m->dev = 0; }

uint8_t icm_model_peek(const icm_model_t *m, int b, uint8_t reg) { return m->regs[b & 3][reg & 0x7F]; }

void icm_model_mag_sample(icm_model_t *m) { m->mag_drdy = 1; }
