//! The policy service: one process per agent, turning each frame into that agent's actions for
//! every arena. Brains are scripted today ([`brains`]); learned ones come with the learning issue.

pub mod brains;
pub mod stage;
