// tether-sim: thin main; everything is in sim/cli.cpp (library tether_sim).
#include "sim/cli.hpp"

int main(int argc, char** argv) { return tether::sim::run_cli(argc, argv); }
