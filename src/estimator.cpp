// placeholder until implemented
#include "skid/estimator.hpp"
