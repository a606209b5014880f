// Portable core of the Campata RTK firmware; see rtk_packet.h.
#include "rtk_packet.h"

#include <string.h>

namespace campata {

namespace {

uint32_t u32(const uint8_t* p) { return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24; }
int32_t i32(const uint8_t* p) { return int32_t(u32(p)); }
uint16_t u16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }
void put16(uint8_t* p, uint16_t v) { p[0] = uint8_t(v); p[1] = uint8_t(v >> 8); }
void put32(uint8_t* p, uint32_t v) { for (int i = 0; i < 4; i++) p[i] = uint8_t(v >> (8 * i)); }

// Days since 1970-01-01 of a proleptic Gregorian date (the era-based civil-calendar conversion).
int64_t days_from_civil(int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = unsigned(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + int64_t(doe) - 719468;
}

void civil_from_days(int64_t z, int* y, unsigned* m, unsigned* d) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const unsigned doe = unsigned(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  *d = doy - (153 * mp + 2) / 5 + 1;
  *m = mp < 10 ? mp + 3 : mp - 9;
  *y = int(int64_t(yoe) + era * 400 + (*m <= 2));
}

// NAV-PVT fixType / flags -> RTK characteristic fixType (spec table, offset 1).
uint8_t fix_type(const uint8_t* pvt) {
  const uint8_t fix = pvt[20], flags = pvt[21];
  const bool ok = flags & 0x01;
  const uint8_t carr = (flags >> 6) & 0x03;
  if (!ok || fix == 0 || fix == 5) return 0;
  if (fix == 1) return 5;
  if (carr == 2) return 4;
  if (carr == 1) return 3;
  if (flags & 0x02) return 2;
  return 1;
}

}  // namespace

uint16_t crc16_ccitt_false(const uint8_t* data, size_t length) {
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < length; i++) {
    crc ^= uint16_t(data[i]) << 8;
    for (int bit = 0; bit < 8; bit++) crc = (crc & 0x8000) ? uint16_t((crc << 1) ^ 0x1021) : uint16_t(crc << 1);
  }
  return crc;
}

void ubx_checksum(const uint8_t* data, size_t length, uint8_t* ck_a, uint8_t* ck_b) {
  uint8_t a = 0, b = 0;
  for (size_t i = 0; i < length; i++) {
    a = uint8_t(a + data[i]);
    b = uint8_t(b + a);
  }
  *ck_a = a;
  *ck_b = b;
}

bool UbxParser::feed(uint8_t byte) {
  switch (state_) {
    case State::kSync1:
      if (byte == 0xB5) state_ = State::kSync2;
      return false;
    case State::kSync2:
      state_ = byte == 0x62 ? State::kClass : (byte == 0xB5 ? State::kSync2 : State::kSync1);
      ck_a_ = ck_b_ = 0;
      return false;
    case State::kClass:
      frame_.cls = byte; add(byte); state_ = State::kId;
      return false;
    case State::kId:
      frame_.id = byte; add(byte); state_ = State::kLen1;
      return false;
    case State::kLen1:
      frame_.length = byte; add(byte); state_ = State::kLen2;
      return false;
    case State::kLen2:
      frame_.length |= uint16_t(byte) << 8; add(byte);
      index_ = 0;
      keep_ = frame_.length <= kUbxMaxPayload;
      if (frame_.length > 1024) {  // no rover message is this long: corruption, hunt again
        state_ = State::kSync1;
        return false;
      }
      state_ = frame_.length ? State::kPayload : State::kCkA;
      return false;
    case State::kPayload:
      if (keep_) frame_.payload[index_] = byte;
      add(byte);
      if (++index_ == frame_.length) state_ = State::kCkA;
      return false;
    case State::kCkA:
      got_a_ = byte; state_ = State::kCkB;
      return false;
    case State::kCkB:
      state_ = State::kSync1;
      if (got_a_ != ck_a_ || byte != ck_b_) {
        bad_checksums_++;
        return false;
      }
      return keep_;
  }
  return false;
}

bool EpochAssembler::push(const UbxFrame& f) {
  if (f.cls != 0x01) return false;
  if (f.id == 0x07 && f.length == 92) {  // NAV-PVT
    bool emitted = false;
    if (have_pvt_) {
      pack(nullptr);
      emitted = true;
    }
    memcpy(pvt_, f.payload, 92);
    have_pvt_ = true;
    return emitted;  // the caller sends value() before feeding more bytes
  }
  if (f.id == 0x14 && f.length == 36 && have_pvt_ && u32(f.payload + 4) == u32(pvt_)) {  // NAV-HPPOSLLH
    pack(f.payload);
    have_pvt_ = false;
    return true;
  }
  if (f.id == 0x61 && f.length == 4 && have_pvt_ && u32(f.payload) == u32(pvt_)) {  // NAV-EOE
    pack(nullptr);
    have_pvt_ = false;
    return true;
  }
  return false;
}

void EpochAssembler::pack(const uint8_t* hp) {
  uint8_t* v = value_;
  memset(v, 0, kRtkValueLength);
  const uint8_t* p = pvt_;
  const bool utc_valid = (p[11] & 0x03) == 0x03;
  v[0] = kRtkLayoutVersion;
  v[1] = fix_type(p);
  v[2] = uint8_t((utc_valid ? 0x01 : 0) | (hp ? 0x02 : 0));
  v[3] = p[23];
  put32(v + 4, u32(p));
  if (hp) {
    memcpy(v + 8, hp + 8, 16);   // lon, lat, height, hMSL (same units as the spec)
    memcpy(v + 24, hp + 24, 4);  // lonHp, latHp, heightHp, hMSLHp
    memcpy(v + 28, hp + 28, 8);  // hAcc, vAcc in 0.1 mm
  } else {
    memcpy(v + 8, p + 24, 16);   // NAV-PVT lon, lat, height, hMSL: same order and units
    put32(v + 28, u32(p + 40) * 10);  // mm -> 0.1 mm
    put32(v + 32, u32(p + 44) * 10);
  }
  if (utc_valid) {
    // UTC = date + time + nano (signed), rounded to ms, carried through the calendar.
    const int64_t days = days_from_civil(u16(p + 4), p[6], p[7]);
    int64_t ms = (days * 86400 + p[8] * 3600 + p[9] * 60 + p[10]) * 1000;
    const int32_t nano = i32(p + 16);
    ms += (nano >= 0 ? nano + 500000 : nano - 500000) / 1000000;
    int64_t secs = ms / 1000, rem = ms % 1000;
    if (rem < 0) { rem += 1000; secs -= 1; }
    int64_t day = secs / 86400, sod = secs % 86400;
    if (sod < 0) { sod += 86400; day -= 1; }
    int y; unsigned mo, d;
    civil_from_days(day, &y, &mo, &d);
    put16(v + 36, uint16_t(y));
    v[38] = uint8_t(mo); v[39] = uint8_t(d);
    v[40] = uint8_t(sod / 3600); v[41] = uint8_t(sod / 60 % 60); v[42] = uint8_t(sod % 60);
    put16(v + 44, uint16_t(rem));
  }
  v[43] = seq_++;
  put16(v + 46, crc16_ccitt_false(v, 46));
}

size_t build_cfg_valset(uint8_t* out, size_t capacity) {
  static const struct { uint32_t key; uint8_t value; } items[] = {
      {0x20910007, 1},  // CFG-MSGOUT-UBX_NAV_PVT_UART1
      {0x20910034, 1},  // CFG-MSGOUT-UBX_NAV_HPPOSLLH_UART1
      {0x20910160, 1},  // CFG-MSGOUT-UBX_NAV_EOE_UART1
      {0x10730004, 1},  // CFG-UART1INPROT-RTCM3X
  };
  const size_t payload = 4 + sizeof(items) / sizeof(items[0]) * 5;
  if (capacity < payload + 8) return 0;
  out[0] = 0xB5; out[1] = 0x62; out[2] = 0x06; out[3] = 0x8A;
  put16(out + 4, uint16_t(payload));
  uint8_t* q = out + 6;
  q[0] = 0x00;         // version
  q[1] = 0x01 | 0x02;  // layers: RAM + BBR
  q[2] = q[3] = 0;
  q += 4;
  for (const auto& item : items) {
    put32(q, item.key);
    q[4] = item.value;
    q += 5;
  }
  ubx_checksum(out + 2, payload + 4, out + 6 + payload, out + 7 + payload);
  return payload + 8;
}

}  // namespace campata
