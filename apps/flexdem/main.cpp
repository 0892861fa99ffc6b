#include "engine_bench.hpp"
int main() { return flexdem::bench::run_engine_bench({}); }
