//! `lnt-actor`: the actor role. An actor steps its environments under the Leave No Trace
//! controller (`lnt_shared::lnt`), asks a snapshot of the reset ensemble to approve every forward
//! action, and sends its transitions to the learner.
