#include <iostream>

#include "mc/app.hpp"

int main(int argc, char** argv) { return tether::mc::mc_main(argc, argv, std::cout); }
