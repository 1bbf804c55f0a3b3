//! The policy service: one process per agent, turning each frame into that agent's actions for
//! every arena, with a scripted brain ([`brains`]) or a learned actor ([`learned`]); and the
//! policies' place taken by the program that started the run ([`external`]).

pub mod brains;
pub mod external;
pub mod learned;
pub mod stage;
