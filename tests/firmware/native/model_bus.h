// I2cBus over the ICM-20948 register model (firmware/sim/icm20948_model.c), as the harness's TWI.
#pragma once
#include "i2c.h"
#include "icm20948_model.h"

struct ModelBus : npulse::I2cBus {
  icm_model_t m;
  int transfers = 0;
  explicit ModelBus(uint8_t addr = 0x68) { icm_model_init(&m, addr); }
  bool write(uint8_t addr7, const uint8_t* data, uint8_t n) override {
    ++transfers;
    bool ok = icm_model_start(&m, addr7, 0);
    for (uint8_t i = 0; ok && i < n; ++i) ok = icm_model_write(&m, data[i]);
    icm_model_stop(&m);
    return ok;
  }
  bool read(uint8_t addr7, uint8_t reg, uint8_t* out, uint8_t n) override {
    ++transfers;
    bool ok = icm_model_start(&m, addr7, 0) && icm_model_write(&m, reg) && icm_model_start(&m, addr7, 1);
    for (uint8_t i = 0; ok && i < n; ++i) out[i] = icm_model_read(&m);
    icm_model_stop(&m);
    return ok;
  }
};
