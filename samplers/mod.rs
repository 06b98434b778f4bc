//! Sampler plugins, one file each. To add one: write `samplers/NAME.rs` with `NAME` and
//! `create`, then add its name to the list below.

crate::plugins! {
    SAMPLERS: crate::render::sampler::SamplerConstructor, "sampler";
    halton,
    stratified,
    independent,
    zero_two,
}
