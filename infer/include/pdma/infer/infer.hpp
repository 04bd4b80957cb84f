// pdma::infer — load a self-verifying pinning model and make certified pinning decisions in microseconds.
#pragma once

#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/infer/sha256.hpp"
