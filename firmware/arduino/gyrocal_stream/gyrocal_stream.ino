// gyrocal_stream: an MPU-6050 or MPU-9250 on I2C, streamed in counts for gyrocal record.
//
// It sets the gyro's full scale, the digital low-pass filter and the output data rate, paces
// itself by the chip's data-ready interrupt, and prints one header line, then one line per sample:
//
//   # gyrocal-stream/1 sensor=MPU-6050 fs_dps=250 fs_g=2 dlpf_cfg=1 dlpf_hz=188 lsb_per_dps=131 ...
//   t_us,seq,gx,gy,gz,ax,ay,az,temp
//
// t_us is micros() when the data-ready interrupt came, seq counts the data-ready interrupts (a gap
// is a sample the sketch or the serial link could not carry), the rest are the chip's registers,
// in counts. The
// format is in gyrocal's docs/file-formats.md; wiring and flashing in docs/recording.md.
//
// Wiring (Uno): VCC 5 V (a GY-521 board has its regulator), GND, SDA A4, SCL A5, INT pin 2.
// The settings below are compile-time: change them here or with -D (make GYROCAL_ODR_HZ=...).
// A byte from the host ('h') prints the header again.
//
// Register addresses and scales: MPU-6000/MPU-6050 Register Map and Descriptions RM-MPU-6000A-00
// rev 4.2 and Product Specification PS-MPU-6000A-00 rev 3.4; MPU-9250 Register Map RM-MPU-9250A-00
// rev 1.6 and Product Specification PS-MPU-9250A-01 rev 1.1.
#include <Wire.h>
#include <avr/sleep.h>

#ifndef GYROCAL_GYRO_FS_SEL
#define GYROCAL_GYRO_FS_SEL 0  // 0: +-250 deg/s, 1: 500, 2: 1000, 3: 2000
#endif
#ifndef GYROCAL_ACCEL_FS_SEL
#define GYROCAL_ACCEL_FS_SEL 0  // 0: +-2 g, 1: 4, 2: 8, 3: 16
#endif
#ifndef GYROCAL_DLPF_CFG
#define GYROCAL_DLPF_CFG 1  // 1: 188 Hz (MPU-6050) or 184 Hz (MPU-9250) gyro bandwidth, 1 kHz internal rate
#endif
#ifndef GYROCAL_ODR_HZ
#define GYROCAL_ODR_HZ 200  // the output data rate: the internal rate / (1 + SMPLRT_DIV)
#endif
#ifndef GYROCAL_BAUD
#define GYROCAL_BAUD 500000  // carries 1 kHz of 50-character lines; 115200 carries 200 Hz
#endif
#ifndef GYROCAL_I2C_ADDRESS
#define GYROCAL_I2C_ADDRESS 0x68  // AD0 low; 0x69 with AD0 high
#endif
#ifndef GYROCAL_INT_PIN
#define GYROCAL_INT_PIN 2  // the Uno's INT0
#endif

namespace {

const uint8_t kSmplrtDiv = 0x19, kConfig = 0x1A, kGyroConfig = 0x1B, kAccelConfig = 0x1C;
const uint8_t kIntPinCfg = 0x37, kIntEnable = 0x38, kAccelXoutH = 0x3B;
const uint8_t kPwrMgmt1 = 0x6B, kWhoAmI = 0x75;

// The gyro's bandwidth, Hz, for DLPF_CFG 0 to 7 (the datasheets' tables).
const uint16_t kDlpf6050Hz[8] = {256, 188, 98, 42, 20, 10, 5, 0};
const uint16_t kDlpf9250Hz[8] = {250, 184, 92, 41, 20, 10, 5, 3600};

volatile bool ready = false;
volatile uint32_t ready_us = 0;
volatile uint32_t ready_seq = 0;  // the interrupts so far: a sample not printed leaves a gap
uint8_t who = 0;

void on_data_ready() {
  ready_us = micros();
  ++ready_seq;
  ready = true;
}

void write_register(uint8_t reg, uint8_t value) {
  Wire.beginTransmission(GYROCAL_I2C_ADDRESS);
  Wire.write(reg);
  Wire.write(value);
  Wire.endTransmission();
}

// Reads n registers from reg on; false when the chip did not answer with all of them.
bool read_registers(uint8_t reg, uint8_t* out, uint8_t n) {
  Wire.beginTransmission(GYROCAL_I2C_ADDRESS);
  Wire.write(reg);
  if (Wire.endTransmission(false) != 0) return false;
  if (Wire.requestFrom(static_cast<uint8_t>(GYROCAL_I2C_ADDRESS), n) != n) return false;
  for (uint8_t i = 0; i < n; ++i) out[i] = Wire.read();
  return true;
}

bool is_9250() { return who == 0x71 || who == 0x73; }

uint16_t internal_rate_hz() { return GYROCAL_DLPF_CFG == 0 || GYROCAL_DLPF_CFG == 7 ? 8000 : 1000; }

uint8_t sample_divider() {
  const uint16_t div = internal_rate_hz() / GYROCAL_ODR_HZ;
  return div < 1 ? 0 : div > 256 ? 255 : static_cast<uint8_t>(div - 1);
}

// One line with every setting record needs: the scales (the datasheets' sensitivities), the rate
// and the temperature formula (temp_c = counts / temp_lsb_per_c + temp_offset_c).
void print_header() {
  static const char* const kLsbPerDps[4] = {"131", "65.5", "32.8", "16.4"};
  Serial.print(F("# gyrocal-stream/1 sensor="));
  Serial.print(is_9250() ? F("MPU-9250") : F("MPU-6050"));
  Serial.print(F(" who_am_i=0x"));
  Serial.print(who, HEX);
  Serial.print(F(" fs_dps="));
  Serial.print(250 << GYROCAL_GYRO_FS_SEL);
  Serial.print(F(" fs_g="));
  Serial.print(2 << GYROCAL_ACCEL_FS_SEL);
  Serial.print(F(" dlpf_cfg="));
  Serial.print(GYROCAL_DLPF_CFG);
  Serial.print(F(" dlpf_hz="));
  Serial.print(is_9250() ? kDlpf9250Hz[GYROCAL_DLPF_CFG] : kDlpf6050Hz[GYROCAL_DLPF_CFG]);
  Serial.print(F(" lsb_per_dps="));
  Serial.print(kLsbPerDps[GYROCAL_GYRO_FS_SEL]);
  Serial.print(F(" lsb_per_g="));
  Serial.print(16384UL >> GYROCAL_ACCEL_FS_SEL);
  Serial.print(F(" odr_hz="));
  Serial.print(internal_rate_hz() / (1 + sample_divider()));
  Serial.print(is_9250() ? F(" temp_lsb_per_c=333.87 temp_offset_c=21") : F(" temp_lsb_per_c=340 temp_offset_c=36.53"));
  Serial.println();
}

void print_int(int16_t v) {
  Serial.print(',');
  Serial.print(v);
}

}  // namespace

void setup() {
  Serial.begin(GYROCAL_BAUD);
  Wire.begin();
  Wire.setClock(400000);
  write_register(kPwrMgmt1, 0x80);  // reset
  delay(100);
  write_register(kPwrMgmt1, 0x01);  // awake, clocked by the x gyro's PLL
  delay(100);                       // the gyro's start-up time, 30 ms typical
  read_registers(kWhoAmI, &who, 1);
  if (who != 0x68 && !is_9250()) {
    Serial.print(F("gyrocal_stream: no MPU-6050 or MPU-9250 at 0x"));
    Serial.print(GYROCAL_I2C_ADDRESS, HEX);
    Serial.print(F(" (WHO_AM_I 0x"));
    Serial.print(who, HEX);
    Serial.println(F("): check the wiring"));
  }
  write_register(kConfig, GYROCAL_DLPF_CFG);
  write_register(kSmplrtDiv, sample_divider());
  write_register(kGyroConfig, GYROCAL_GYRO_FS_SEL << 3);
  write_register(kAccelConfig, GYROCAL_ACCEL_FS_SEL << 3);
  write_register(kIntPinCfg, 0x10);  // INT active high, a 50 us pulse, cleared by any read
  write_register(kIntEnable, 0x01);  // the data-ready interrupt
  print_header();
  pinMode(GYROCAL_INT_PIN, INPUT);
  attachInterrupt(digitalPinToInterrupt(GYROCAL_INT_PIN), on_data_ready, RISING);
  set_sleep_mode(SLEEP_MODE_IDLE);
}

void loop() {
  while (Serial.available() > 0)
    if (Serial.read() == 'h') print_header();
  noInterrupts();
  if (!ready) {
    sleep_enable();
    interrupts();
    sleep_cpu();  // until the next interrupt: data ready, the millis() timer or the serial port
    sleep_disable();
    return;
  }
  ready = false;
  const uint32_t t_us = ready_us;
  const uint32_t n = ready_seq - 1;
  interrupts();
  uint8_t r[14];
  if (!read_registers(kAccelXoutH, r, sizeof r)) return;  // a sample lost: its seq is never printed
  // The registers: accel x, y, z, temperature, gyro x, y, z, each big-endian.
  int16_t v[7];
  for (uint8_t i = 0; i < 7; ++i) v[i] = static_cast<int16_t>((r[2 * i] << 8) | r[2 * i + 1]);
  Serial.print(t_us);
  Serial.print(',');
  Serial.print(n);
  print_int(v[4]);
  print_int(v[5]);
  print_int(v[6]);
  print_int(v[0]);
  print_int(v[1]);
  print_int(v[2]);
  print_int(v[3]);
  Serial.println();
}
