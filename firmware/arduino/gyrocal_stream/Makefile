# gyrocal_stream with Debian's arduino-mk (apt install arduino-mk; docs/recording.md):
#   make                                   build for an Uno (BOARD_TAG=nano, mega, ... for others)
#   make upload MONITOR_PORT=/dev/ttyACM0  flash it
#   make GYROCAL_ODR_HZ=500 GYROCAL_GYRO_FS_SEL=1 upload ...   other settings (gyrocal_stream.ino)
ARDUINO_DIR ?= /usr/share/arduino
ARDMK_DIR ?= /usr/share/arduino
AVR_TOOLS_DIR ?= /usr
BOARD_TAG ?= uno
TARGET = gyrocal_stream
ARDUINO_LIBS = Wire
CFLAGS_STD = -std=gnu11
CXXFLAGS_STD = -std=gnu++11
# Debian 12's avr-gcc 5.4 defines DECIMAL_DIG for C only; the Arduino core's WString.cpp needs it in C++.
CPPFLAGS += -DDECIMAL_DIG=__DECIMAL_DIG__
# The sketch's settings, given on the command line.
settings := GYROCAL_GYRO_FS_SEL GYROCAL_ACCEL_FS_SEL GYROCAL_DLPF_CFG GYROCAL_ODR_HZ GYROCAL_BAUD \
            GYROCAL_I2C_ADDRESS GYROCAL_INT_PIN
CPPFLAGS += $(foreach s,$(settings),$(if $($(s)),-D$(s)=$($(s))))
ifdef GYROCAL_BAUD
MONITOR_BAUDRATE = $(GYROCAL_BAUD)
else
MONITOR_BAUDRATE = 500000
endif
include $(ARDMK_DIR)/Arduino.mk
