//! The solver plugins, one file each, looked up by name (`--solver`): each minimizes one
//! pixel channel's [`crate::optimizer::Problem`] under its bounds. `fast` is an alias of the
//! recommended one.

crate::plugins! {
    SOLVERS: super::SolverConstructor, "solver";
    paper,
    active,
    pgs,
    exact;
    aliases: "fast" => active,
}
