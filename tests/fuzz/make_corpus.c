/* Writes the seed corpus of fuzz_decoder: for each golden vector file given, one binary
 * file in outdir holding a chunk-selector byte and the vector's wire frame, plus one file
 * with all frames back to back. Usage: make_corpus outdir vector.txt ... */
#include <stdio.h>
#include <string.h>

static int read_frame(const char* path, unsigned char* out, size_t cap, size_t* len) {
  char line[4096];
  FILE* f = fopen(path, "r");
  *len = 0;
  if (!f) return 0;
  while (fgets(line, sizeof line, f)) {
    if (strncmp(line, "frame = ", 8) == 0) {
      const char* p = line + 8;
      unsigned b;
      int used;
      while (*len < cap && sscanf(p, "%2x%n", &b, &used) == 1) {
        out[(*len)++] = (unsigned char)b;
        p += used;
        while (*p == ' ') ++p;
      }
    }
  }
  fclose(f);
  return *len > 0;
}

int main(int argc, char** argv) {
  static unsigned char all[65536];
  size_t all_len = 1;
  int i;
  char path[4096];
  FILE* out;
  if (argc < 3) {
    fprintf(stderr, "usage: make_corpus outdir vector.txt ...\n");
    return 2;
  }
  all[0] = 3;
  for (i = 2; i < argc; ++i) {
    unsigned char frame[1024];
    size_t len;
    const char* base = strrchr(argv[i], '/');
    if (!read_frame(argv[i], frame + 1, sizeof frame - 1, &len)) {
      fprintf(stderr, "no frame in %s\n", argv[i]);
      return 1;
    }
    frame[0] = (unsigned char)i;
    snprintf(path, sizeof path, "%s/%s.bin", argv[1], base ? base + 1 : argv[i]);
    out = fopen(path, "wb");
    if (!out || fwrite(frame, 1, len + 1, out) != len + 1) return 1;
    fclose(out);
    if (all_len + len < sizeof all) {
      memcpy(all + all_len, frame + 1, len);
      all_len += len;
    }
  }
  snprintf(path, sizeof path, "%s/all_frames.bin", argv[1]);
  out = fopen(path, "wb");
  if (!out || fwrite(all, 1, all_len, out) != all_len) return 1;
  fclose(out);
  return 0;
}
