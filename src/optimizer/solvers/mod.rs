//! The solver plugins, one file each, looked up by name (`--solver`): each minimizes one
//! pixel channel's [`crate::optimizer::Problem`] under its bounds.

crate::plugins! {
    SOLVERS: super::SolverConstructor;
    paper,
    active,
    pgs,
    exact,
}
