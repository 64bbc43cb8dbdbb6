// An Arduino Uno with an MPU-6050 on its I2C bus, for the test of firmware/arduino/gyrocal_stream:
// the sketch's ELF runs on simavr's ATmega328P at 16 MHz, and this program is the rest of the
// board.
//
//   mpu6050_board SKETCH_ELF SAMPLES_CSV [mpu9250]
//
// With mpu9250 the chip answers as an MPU-9250 does (RM-MPU-9250A-00 rev 1.6): WHO_AM_I 0x71 and
// the temperature as (T - 21) * 333.87; its gyro and accelerometer registers are the MPU-6050's.
//
// - The MPU-6050 answers at 0x68 with the registers the sketch uses (RM-MPU-6000A-00 rev 4.2):
//   WHO_AM_I, PWR_MGMT_1 (reset, sleep), SMPLRT_DIV, CONFIG (DLPF_CFG: the internal rate is 8 kHz
//   at 0 and 7, 1 kHz otherwise), GYRO_CONFIG and ACCEL_CONFIG (the full scales), INT_PIN_CFG,
//   INT_ENABLE, INT_STATUS and the 14 data registers from 0x3B, auto-incremented.
// - At each sample of its output data rate (in the AVR's time) it takes the row of SAMPLES_CSV (a
//   gyrocal log: t,gx,gy,gz,ax,ay,az,temp in s, deg/s, m/s^2, deg C) nearest that time, puts it in
//   the data registers in counts at the full scales the sketch set (saturated to 16 bits; the
//   temperature as (T - 36.53) * 340), and pulses INT on the Uno's pin 2 (PD2) for 50 us.
// - The UART is a pseudo-terminal: its slave's path is the first line of standard output. As an
//   Uno does when a host opens its port (DTR), the AVR starts from reset when the slave is opened.
//   The AVR runs as fast as the host can, not in real time; a full pty holds it back.
// - When the samples are used up, the master is closed (the device is gone) and the program ends,
//   printing what it served on standard error.
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <poll.h>
#include <pty.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_twi.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_irq.h>
#include <simavr/sim_time.h>
#include <sstream>
#include <string>
#include <termios.h>
#include <unistd.h>
#include <vector>

namespace {

constexpr std::uint8_t kAddress = 0x68;
constexpr std::uint8_t kSmplrtDiv = 0x19, kConfig = 0x1A, kGyroConfig = 0x1B, kAccelConfig = 0x1C;
constexpr std::uint8_t kIntEnable = 0x38, kIntStatus = 0x3A, kAccelXoutH = 0x3B, kPwrMgmt1 = 0x6B, kWhoAmI = 0x75;
constexpr double kGravity = 9.80665;

struct Row {
  double t, g[3], a[3], temp;
};

std::vector<Row> read_samples(const char* path) {
  std::ifstream in(path);
  std::vector<Row> rows;
  std::string line;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {  // t,gx,gy,gz,ax,ay,az,temp
      header = true;
      if (line.rfind("t,gx,gy,gz,ax,ay,az,temp", 0) != 0) {
        std::fprintf(stderr, "mpu6050_board: %s: the columns must be t,gx,gy,gz,ax,ay,az,temp\n", path);
        std::exit(2);
      }
      continue;
    }
    std::istringstream s(line);
    Row r{};
    char comma = 0;
    s >> r.t >> comma >> r.g[0] >> comma >> r.g[1] >> comma >> r.g[2] >> comma >> r.a[0] >> comma >> r.a[1] >> comma >>
        r.a[2] >> comma >> r.temp;
    if (!s) {
      std::fprintf(stderr, "mpu6050_board: %s: not a sample: %s\n", path, line.c_str());
      std::exit(2);
    }
    rows.push_back(r);
  }
  if (rows.size() < 2) {
    std::fprintf(stderr, "mpu6050_board: %s: fewer than 2 samples\n", path);
    std::exit(2);
  }
  return rows;
}

std::uint16_t counts(double value, double per_unit) {
  const double c = std::round(value * per_unit);
  return static_cast<std::uint16_t>(static_cast<std::int16_t>(c > 32767 ? 32767 : c < -32768 ? -32768 : c));
}

struct Board {
  avr_t* avr = nullptr;
  std::vector<Row> rows;
  double file_rate_hz = 0;
  std::array<std::uint8_t, 128> reg{};
  std::uint8_t pointer = 0;
  bool selected = false, reading = false, pointer_set = false;
  avr_irq_t* twi_in = nullptr;
  avr_irq_t* int_pin = nullptr;
  int master = -1;
  std::string tx;
  std::size_t served = 0, lines = 0;
  bool mpu9250 = false;
  bool ticking = false, done = false;

  void reset_registers() {
    reg.fill(0);
    reg[kPwrMgmt1] = 0x40;  // asleep after power-up
    reg[kWhoAmI] = mpu9250 ? 0x71 : kAddress;
  }
  bool asleep() const { return (reg[kPwrMgmt1] & 0x40) != 0; }
  double odr_hz() const {
    const int dlpf = reg[kConfig] & 7;
    return (dlpf == 0 || dlpf == 7 ? 8000.0 : 1000.0) / (1 + reg[kSmplrtDiv]);
  }

  // The sample at the AVR's time now into the data registers.
  void load_sample() {
    const double t = static_cast<double>(avr->cycle) / avr->frequency;
    const auto k = static_cast<std::size_t>(std::llround((t - rows.front().t) * file_rate_hz));
    if (k >= rows.size()) {
      done = true;
      return;
    }
    const Row& r = rows[k];
    const double lsb_per_dps = 131.0 / (1 << ((reg[kGyroConfig] >> 3) & 3));
    const double lsb_per_g = 16384.0 / (1 << ((reg[kAccelConfig] >> 3) & 3));
    std::array<std::uint16_t, 7> v{};
    for (int i = 0; i < 3; ++i) {
      v[i] = counts(r.a[i] / kGravity, lsb_per_g);
      v[4 + i] = counts(r.g[i], lsb_per_dps);
    }
    v[3] = mpu9250 ? counts(r.temp - 21, 333.87) : counts(r.temp - 36.53, 340);
    for (std::size_t i = 0; i < 7; ++i) {
      reg[kAccelXoutH + 2 * i] = static_cast<std::uint8_t>(v[i] >> 8);
      reg[kAccelXoutH + 2 * i + 1] = static_cast<std::uint8_t>(v[i] & 0xFF);
    }
    ++served;
  }

  void twi(avr_twi_msg_t m) {
    if ((m.msg & TWI_COND_STOP) != 0) selected = false;
    if ((m.msg & (TWI_COND_START | TWI_COND_ADDR)) != 0) {
      selected = (m.addr >> 1) == kAddress;
      reading = (m.addr & 1) != 0;
      pointer_set = false;
      if (selected) avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, m.addr, 1));
      return;
    }
    if (!selected) return;
    if ((m.msg & TWI_COND_WRITE) != 0) {
      avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, m.addr, 1));
      if (!pointer_set) {
        pointer = m.data & 0x7F;
        pointer_set = true;
        return;
      }
      write_register(pointer, m.data);
      pointer = static_cast<std::uint8_t>((pointer + 1) & 0x7F);
    }
    if ((m.msg & TWI_COND_READ) != 0) {
      const std::uint8_t value = reg[pointer];
      if (pointer == kIntStatus) reg[kIntStatus] = 0;  // cleared by its read
      pointer = static_cast<std::uint8_t>((pointer + 1) & 0x7F);
      avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_READ, m.addr, value));
    }
  }

  void write_register(std::uint8_t r, std::uint8_t value) {
    if (r == kPwrMgmt1 && (value & 0x80) != 0) {
      reset_registers();
      return;
    }
    if (r == kWhoAmI || r == kIntStatus || (r >= kAccelXoutH && r < kAccelXoutH + 14)) return;  // read-only
    reg[r] = value;
    if (r == kPwrMgmt1 && !asleep() && !ticking) start_ticks();
  }

  void start_ticks();
  void flush_tx() {
    std::size_t at = 0;
    while (at < tx.size()) {
      const ssize_t n = ::write(master, tx.data() + at, tx.size() - at);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno == EAGAIN) {
        pollfd p{master, POLLOUT, 0};
        (void)::poll(&p, 1, 100);
        continue;
      }
      if (n <= 0) {  // the host closed the port
        done = true;
        break;
      }
      at += static_cast<std::size_t>(n);
    }
    tx.clear();
  }
};

avr_cycle_count_t int_low(avr_t* /*avr*/, avr_cycle_count_t /*when*/, void* param) {
  avr_raise_irq(static_cast<Board*>(param)->int_pin, 0);
  return 0;
}

avr_cycle_count_t sample_tick(avr_t* avr, avr_cycle_count_t when, void* param) {
  auto* b = static_cast<Board*>(param);
  if (b->asleep()) {
    b->ticking = false;
    return 0;
  }
  b->load_sample();
  b->reg[kIntStatus] |= 1;  // DATA_RDY_INT
  if ((b->reg[kIntEnable] & 1) != 0) {
    avr_raise_irq(b->int_pin, 1);
    avr_cycle_timer_register_usec(avr, 50, int_low, b);
  }
  return when + avr_usec_to_cycles(avr, static_cast<std::uint32_t>(std::lround(1e6 / b->odr_hz())));
}

void Board::start_ticks() {
  ticking = true;
  avr_cycle_timer_register(avr, avr_usec_to_cycles(avr, static_cast<std::uint32_t>(std::lround(1e6 / odr_hz()))),
                           sample_tick, this);
}

void on_twi(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  avr_twi_msg_irq_t m{};
  m.u.v = value;
  static_cast<Board*>(param)->twi(m.u.twi);
}

void on_uart(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* b = static_cast<Board*>(param);
  b->tx.push_back(static_cast<char>(value & 0xFF));
  if (b->tx.back() == '\n') {
    ++b->lines;
    if (b->tx.size() > 4096) b->flush_tx();
  }
}

void no_real_time(avr_t* /*avr*/, avr_cycle_count_t /*how_long*/) {}

// simavr's messages go to standard error (standard output carries the pty's path).
void to_stderr(avr_t* /*avr*/, int level, const char* format, va_list ap) {
  if (level <= LOG_WARNING) std::vfprintf(stderr, format, ap);
}

// The pty; returns once the host has opened its slave (the master stops reporting a hang-up).
int open_pty() {
  int master = -1, slave = -1;
  char name[256];
  if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) {
    std::perror("mpu6050_board: openpty");
    std::exit(2);
  }
  termios t{};
  ::tcgetattr(slave, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(slave, TCSANOW, &t);
  ::close(slave);
  std::printf("%s\n", name);
  std::fflush(stdout);
  for (;;) {
    pollfd p{master, POLLIN, 0};
    (void)::poll(&p, 1, 0);
    if ((p.revents & POLLHUP) == 0) break;
    ::usleep(10000);
  }
  ::usleep(50000);  // the host's port settings (and its flush of pending input) come first
  ::fcntl(master, F_SETFL, ::fcntl(master, F_GETFL) | O_NONBLOCK);
  return master;
}

// Bytes from the host into the AVR's receiver.
void host_input(Board& b, avr_irq_t* uart_in) {
  char buf[64];
  const ssize_t n = ::read(b.master, buf, sizeof buf);
  for (ssize_t i = 0; i < n; ++i) avr_raise_irq(uart_in, static_cast<std::uint8_t>(buf[i]));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4 || (argc == 4 && std::strcmp(argv[3], "mpu9250") != 0)) {
    std::fprintf(stderr, "usage: mpu6050_board SKETCH_ELF SAMPLES_CSV [mpu9250]\n");
    return 2;
  }
  Board b;
  b.mpu9250 = argc == 4;
  b.rows = read_samples(argv[2]);
  b.file_rate_hz = static_cast<double>(b.rows.size() - 1) / (b.rows.back().t - b.rows.front().t);
  avr_global_logger_set(to_stderr);
  elf_firmware_t firmware{};
  if (elf_read_firmware(argv[1], &firmware) != 0) {
    std::fprintf(stderr, "mpu6050_board: %s: not an AVR ELF\n", argv[1]);
    return 2;
  }
  std::strcpy(firmware.mmcu, "atmega328p");
  firmware.frequency = 16000000;
  b.avr = avr_make_mcu_by_name(firmware.mmcu);
  if (b.avr == nullptr || avr_init(b.avr) != 0) return 2;
  avr_load_firmware(b.avr, &firmware);
  b.avr->sleep = no_real_time;
  b.reset_registers();

  std::uint32_t flags = 0;
  avr_ioctl(b.avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~static_cast<std::uint32_t>(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(b.avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  avr_irq_register_notify(avr_io_getirq(b.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart, &b);
  avr_irq_t* uart_in = avr_io_getirq(b.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(b.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), on_twi, &b);
  b.twi_in = avr_io_getirq(b.avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  b.int_pin = avr_io_getirq(b.avr, AVR_IOCTL_IOPORT_GETIRQ('D'), 2);

  b.master = open_pty();
  int state = cpu_Running;
  std::uint64_t steps = 0;
  while (!b.done && state != cpu_Done && state != cpu_Crashed) {
    state = avr_run(b.avr);
    if ((++steps & 0xFFFF) == 0) {
      if (!b.tx.empty()) b.flush_tx();
      host_input(b, uart_in);
    }
  }
  b.flush_tx();
  std::fprintf(stderr, "mpu6050_board: %zu samples served, %zu lines sent, %.3f s of AVR time%s\n", b.served, b.lines,
               static_cast<double>(b.avr->cycle) / b.avr->frequency, state == cpu_Crashed ? " (the AVR crashed)" : "");
  ::usleep(300000);  // the host reads what is left
  ::close(b.master);
  return state == cpu_Crashed ? 1 : 0;
}
