//! The policy service: one process per agent, turning each frame into that agent's actions for
//! every arena, with a scripted brain ([`brains`]) or a learned actor ([`learned`]).

pub mod brains;
pub mod learned;
pub mod stage;
