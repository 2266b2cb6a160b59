// placeholder until implemented
#include "skid/trajectory.hpp"
