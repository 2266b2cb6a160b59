// placeholder until implemented
#include "skid/sim.hpp"
