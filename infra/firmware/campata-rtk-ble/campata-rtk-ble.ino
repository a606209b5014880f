// Campata reference RTK firmware for an nRF52840 board (Adafruit Feather nRF52840 Express or
// any board of the Adafruit nRF52 Arduino core) wired to a u-blox ZED-F9P over UART.
//
// It serves, as the paper's "Bluetooth module B" (§3.1):
//  - the Campata RTK service / RTK characteristic (read + notify, 48 bytes, layout version 1 in
//    frontend/src/rtk/spec/rtk-characteristic.md): one value per navigation epoch, built from
//    UBX-NAV-PVT + UBX-NAV-HPPOSLLH;
//  - the Nordic UART Service: everything the ZED-F9P sends (NMEA, UBX) goes out on TX, and RTCM 3
//    corrections written to RX (by the Campata page, relayed from an NTRIP caster) go to the
//    receiver's UART, so no phone NTRIP app is needed.
//
// Wiring: ZED-F9P UART1 TX -> board RX (Serial1), ZED-F9P UART1 RX <- board TX, GND, 3V3.
// At start-up the sketch configures the ZED-F9P (RAM + BBR): NAV-PVT, NAV-HPPOSLLH, NAV-EOE on
// UART1 once per epoch, RTCM 3 input on UART1. UART1 must already run at ZED_BAUD.
//
// Build (see ../README.md): Arduino IDE or arduino-cli with the "Adafruit nRF52" core and its
// bundled Bluefruit library; select the Feather nRF52840 Express board.

#include <bluefruit.h>

#include "rtk_packet.h"

static const uint32_t ZED_BAUD = 115200;

// 7c1e0001-3b4f-4a8e-9d61-5f2c0a9e4b17 and ...0002, least significant byte first (Bluefruit order).
static const uint8_t RTK_SERVICE_UUID[16] = {0x17, 0x4b, 0x9e, 0x0a, 0x2c, 0x5f, 0x61, 0x9d,
                                             0x8e, 0x4a, 0x4f, 0x3b, 0x01, 0x00, 0x1e, 0x7c};
static const uint8_t RTK_CHARACTERISTIC_UUID[16] = {0x17, 0x4b, 0x9e, 0x0a, 0x2c, 0x5f, 0x61, 0x9d,
                                                    0x8e, 0x4a, 0x4f, 0x3b, 0x02, 0x00, 0x1e, 0x7c};

BLEService rtkService(RTK_SERVICE_UUID);
BLECharacteristic rtkCharacteristic(RTK_CHARACTERISTIC_UUID);
BLEUart nus;

campata::UbxParser ubx;
campata::EpochAssembler epochs;

// Receiver bytes waiting to go out on NUS TX; sent when a notification's worth (MTU - 3) is
// there or every 20 ms, so NMEA stays timely without one notification per byte.
static uint8_t nusBuffer[244];
static size_t nusFill = 0;
static uint32_t nusLastFlush_ms = 0;

static void flushNus() {
  if (nusFill == 0) return;
  if (Bluefruit.connected() && nus.notifyEnabled()) nus.write(nusBuffer, nusFill);
  nusFill = 0;
  nusLastFlush_ms = millis();
}

static void configureReceiver() {
  uint8_t frame[64];
  const size_t n = campata::build_cfg_valset(frame, sizeof frame);
  Serial1.write(frame, n);
}

static void startAdvertising() {
  Bluefruit.Advertising.addFlags(BLE_GAP_ADV_FLAGS_LE_ONLY_GENERAL_DISC_MODE);
  Bluefruit.Advertising.addTxPower();
  Bluefruit.Advertising.addService(rtkService);
  Bluefruit.ScanResponse.addService(nus);
  Bluefruit.ScanResponse.addName();
  Bluefruit.Advertising.restartOnDisconnect(true);
  Bluefruit.Advertising.setInterval(32, 244);  // 20 ms fast, 152.5 ms slow (units of 0.625 ms)
  Bluefruit.Advertising.setFastTimeout(30);
  Bluefruit.Advertising.start(0);
}

void setup() {
  Serial1.begin(ZED_BAUD);
  // Largest ATT MTU (247) and connection event length: a 48-byte RTK value fits one notification.
  Bluefruit.configPrphBandwidth(BANDWIDTH_MAX);
  Bluefruit.begin();
  Bluefruit.setTxPower(4);
  Bluefruit.setName("Campata RTK");

  nus.begin();

  rtkService.begin();
  rtkCharacteristic.setProperties(CHR_PROPS_READ | CHR_PROPS_NOTIFY);
  rtkCharacteristic.setPermission(SECMODE_OPEN, SECMODE_NO_ACCESS);
  rtkCharacteristic.setFixedLen(campata::kRtkValueLength);
  rtkCharacteristic.begin();

  startAdvertising();
  delay(500);  // the ZED-F9P accepts configuration once its UART is up
  configureReceiver();
}

void loop() {
  // Receiver -> phone: raw stream on NUS, epochs on the RTK characteristic.
  while (Serial1.available()) {
    const uint8_t byte = uint8_t(Serial1.read());
    nusBuffer[nusFill++] = byte;
    if (nusFill == sizeof nusBuffer) flushNus();
    if (ubx.feed(byte) && epochs.push(ubx.frame())) {
      rtkCharacteristic.write(epochs.value(), campata::kRtkValueLength);  // for readers that poll
      if (Bluefruit.connected()) rtkCharacteristic.notify(epochs.value(), campata::kRtkValueLength);
    }
  }
  if (millis() - nusLastFlush_ms >= 20) flushNus();

  // Phone -> receiver: RTCM 3 corrections written to NUS RX go straight to the ZED-F9P.
  while (nus.available()) Serial1.write(uint8_t(nus.read()));
}
