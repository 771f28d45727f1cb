// Runs LIBELAS (MIDDLEBURY preset, one thread) on two raw 8-bit grey images
// for scripts/libelas-compare.sh: libelas W H left.u8 right.u8 DISP_MAX
// OUT.f32 RUNS; prints the median time in ms and writes the left disparity
// (raw f32, negative = invalid). LIBELAS itself (GPL) is fetched from PyPI
// by the script and never part of this repository.
#include "elas.h"
#include <cstdio>
#include <cstdlib>
#include <vector>
#include <chrono>
#include <algorithm>
int main(int argc, char** argv) {
  if (argc != 8) { fprintf(stderr, "usage: libelas W H left.u8 right.u8 DISP_MAX OUT.f32 RUNS\n"); return 2; }
  int w = atoi(argv[1]), h = atoi(argv[2]);
  std::vector<uint8_t> l(w*h), r(w*h);
  FILE* f = fopen(argv[3], "rb");
  if (!f || fread(l.data(), 1, w*h, f) != (size_t)(w*h)) { fprintf(stderr, "cannot read %s\n", argv[3]); return 1; }
  fclose(f);
  f = fopen(argv[4], "rb");
  if (!f || fread(r.data(), 1, w*h, f) != (size_t)(w*h)) { fprintf(stderr, "cannot read %s\n", argv[4]); return 1; }
  fclose(f);
  Elas::parameters p(Elas::MIDDLEBURY);
  p.disp_max = atoi(argv[5]);
  p.postprocess_only_left = true;
  int runs = atoi(argv[7]);
  std::vector<float> d1(w*h), d2(w*h);
  std::vector<double> ms;
  int32_t dims[3] = {w, h, w};
  for (int i = 0; i < runs; i++) {
    Elas elas(p);
    auto t0 = std::chrono::steady_clock::now();
    elas.process(l.data(), r.data(), d1.data(), d2.data(), dims);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  printf("%.1f\n", ms[ms.size()/2]);
  f = fopen(argv[6], "wb"); fwrite(d1.data(), 4, w*h, f); fclose(f);
}
