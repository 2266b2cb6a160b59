// placeholder until implemented
#include "skid/plant.hpp"
