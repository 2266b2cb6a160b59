// placeholder until implemented
#include "skid/ocp.hpp"
