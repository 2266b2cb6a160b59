// placeholder until implemented
#include "skid/solver.hpp"
