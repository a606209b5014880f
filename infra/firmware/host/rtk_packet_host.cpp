// Host build of the firmware's portable core, for tests: reads a UBX/NMEA/RTCM byte stream from
// the file given as argv[1], prints each RTK characteristic value the firmware would notify as one
// hex line, then "cfg " and the CFG-VALSET frame it sends the ZED-F9P at start-up.
#include <stdio.h>

#include "../campata-rtk-ble/rtk_packet.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: %s UBX_LOG\n", argv[0]);
    return 2;
  }
  FILE* file = fopen(argv[1], "rb");
  if (!file) {
    perror(argv[1]);
    return 1;
  }
  campata::UbxParser parser;
  campata::EpochAssembler epochs;
  int c;
  while ((c = fgetc(file)) != EOF) {
    if (parser.feed(uint8_t(c)) && epochs.push(parser.frame())) {
      for (size_t i = 0; i < campata::kRtkValueLength; i++) printf("%02x", epochs.value()[i]);
      printf("\n");
    }
  }
  fclose(file);
  uint8_t cfg[64];
  const size_t n = campata::build_cfg_valset(cfg, sizeof cfg);
  printf("cfg ");
  for (size_t i = 0; i < n; i++) printf("%02x", cfg[i]);
  printf("\n");
  return 0;
}
