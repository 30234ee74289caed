// Umbrella header of the learner: qHebb, inputs, priors, local regressions, self-assessment
// relative to experience, model files.
#pragma once

#include "solar/learn/familiarity.hpp"
#include "solar/learn/familiarity_io.hpp"
#include "solar/learn/model_io.hpp"
#include "solar/learn/params.hpp"
#include "solar/learn/prior.hpp"
#include "solar/learn/qhebb.hpp"
#include "solar/learn/regression.hpp"
#include "solar/learn/regression_io.hpp"
#include "solar/learn/sparse_input.hpp"
