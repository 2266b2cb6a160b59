// placeholder until implemented
#include "skid/metrics.hpp"
