// Entry point of uavkf_bench: Google Benchmark's usual main with two different defaults:
//  * --benchmark_min_time=0.1 (s per repetition), so `make bench` (5 repetitions of every
//    benchmark) finishes in well under a minute. Set here rather than with MinTime() so the
//    names stay plain ("KF/fixed/n6_m3", not "KF/fixed/n6_m3/min_time:0.100").
//  * --benchmark_enable_random_interleaving=true: the repetitions of all benchmarks run in a
//    random order, so a change in machine load during the run (the machine is often shared)
//    spreads over every benchmark instead of biasing the ratios between them.
// Flags given on the command line come later in argv and win.
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

int main(int argc, char** argv) {
  std::string min_time = "--benchmark_min_time=0.1";  // s per repetition
  std::string interleave = "--benchmark_enable_random_interleaving=true";
  std::vector<char*> args{argv[0], min_time.data(), interleave.data()};
  args.insert(args.end(), argv + 1, argv + argc);
  int n = static_cast<int>(args.size());
  args.push_back(nullptr);
  benchmark::Initialize(&n, args.data());
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
