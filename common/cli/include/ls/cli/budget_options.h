#pragma once
// The receive-budget options, registered once for every command that takes a stream (listen,
// record, lightstream-client): --lights N, --layers K, --level K, --rate B, --target-error E,
// --weights equal|cells. They fill a wire::BudgetRequest; wire::budgetFromRequest checks it
// (counts signed, so -5 is refused with a reason, not wrapped) and maps it to the receiver's
// budget.
#include <CLI/CLI.hpp>

#include "ls/wire/budget_request.h"

namespace ls::cli {

/// Adds the six options to `app`; `request` must outlive the parse.
void addBudgetOptions(CLI::App& app, wire::BudgetRequest& request);

}  // namespace ls::cli
