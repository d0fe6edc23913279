//! The learning half: replay memories (uniform and prioritised), the burn Q-networks,
//! and the DQN, DDQN, Duelling and PER algorithms that train them.
//!
//! Not built yet: this arrives with single-process training (issue 3). The crate exists
//! now so the workspace has its final shape and nothing has to move later.
