// Campata RTK characteristic: portable core of the reference firmware (no Arduino dependency).
//
// UbxParser frames UBX bytes from the ZED-F9P (u-blox F9 HPG interface description §3.2, 8-bit
// Fletcher checksum §3.4). EpochAssembler pairs UBX-NAV-PVT with UBX-NAV-HPPOSLLH of the same
// epoch (iTOW) and packs the 48-byte RTK characteristic value, layout version 1, defined in
// frontend/src/rtk/spec/rtk-characteristic.md. build_cfg_valset() makes the UBX-CFG-VALSET frame
// that enables those messages on UART1 and RTCM 3 input for corrections.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace campata {

constexpr size_t kRtkValueLength = 48;
constexpr uint8_t kRtkLayoutVersion = 1;
constexpr size_t kUbxMaxPayload = 128;  // NAV-PVT is 92, NAV-HPPOSLLH 36; longer frames are skipped

uint16_t crc16_ccitt_false(const uint8_t* data, size_t length);
void ubx_checksum(const uint8_t* data, size_t length, uint8_t* ck_a, uint8_t* ck_b);

struct UbxFrame {
  uint8_t cls;
  uint8_t id;
  uint16_t length;
  uint8_t payload[kUbxMaxPayload];
};

// Byte-at-a-time UBX framer. feed() returns true when `frame` holds a complete, checksum-valid
// frame whose payload fits kUbxMaxPayload. Bad checksums and oversized frames are dropped and the
// framer hunts for the next 0xB5 0x62.
class UbxParser {
 public:
  bool feed(uint8_t byte);
  const UbxFrame& frame() const { return frame_; }
  uint32_t bad_checksums() const { return bad_checksums_; }

 private:
  enum class State { kSync1, kSync2, kClass, kId, kLen1, kLen2, kPayload, kCkA, kCkB };
  State state_ = State::kSync1;
  UbxFrame frame_{};
  uint16_t index_ = 0;
  bool keep_ = false;
  uint8_t ck_a_ = 0, ck_b_ = 0, got_a_ = 0;
  uint32_t bad_checksums_ = 0;
  void add(uint8_t byte) { ck_a_ = ck_a_ + byte; ck_b_ = ck_b_ + ck_a_; }
};

// Pairs NAV-PVT and NAV-HPPOSLLH of one epoch; push() returns true when `value` holds a packed
// RTK characteristic value (on HPPOSLLH of the pending PVT's epoch, on NAV-EOE, or on the next
// epoch's PVT when the previous one got no HPPOSLLH).
class EpochAssembler {
 public:
  bool push(const UbxFrame& frame);
  const uint8_t* value() const { return value_; }

 private:
  uint8_t pvt_[92]{};
  bool have_pvt_ = false;
  uint8_t seq_ = 0;
  uint8_t value_[kRtkValueLength]{};
  void pack(const uint8_t* hppos);  // hppos may be null
};

// UBX-CFG-VALSET (RAM + BBR layers): NAV-PVT, NAV-HPPOSLLH and NAV-EOE once per epoch on UART1,
// RTCM 3 accepted on UART1. Returns the frame length written to `out` (needs 8 + 24 bytes).
size_t build_cfg_valset(uint8_t* out, size_t capacity);

}  // namespace campata
