// placeholder until implemented
#include "skid/controller.hpp"
