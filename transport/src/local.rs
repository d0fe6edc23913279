//! Links over crossbeam channels between threads of one process. Messages pass as
//! values (no encoding), in the order they were sent, and nothing is ever dropped.

use std::collections::HashMap;
use std::time::Duration;

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, TryRecvError, unbounded};
use protocol::{Channel, Message};

use crate::{Link, Rejected, Role, TransportError};

/// The links of one in-process run: a learner, `actors` actors and a supervisor.
pub struct LocalHub {
    inboxes: HashMap<RoleKey, (Sender<Message>, Receiver<Message>)>,
    actors: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum RoleKey {
    Actor(u32),
    Learner,
    Supervisor,
    Gateway,
}

impl From<Role> for RoleKey {
    fn from(role: Role) -> Self {
        match role {
            Role::Actor(n) => RoleKey::Actor(n),
            Role::Learner => RoleKey::Learner,
            Role::Supervisor => RoleKey::Supervisor,
            Role::Gateway => RoleKey::Gateway,
        }
    }
}

impl LocalHub {
    /// A hub for `actors` actor slots.
    pub fn new(actors: u32) -> Self {
        let roles = (0..actors).map(Role::Actor).chain([Role::Learner, Role::Supervisor]);
        Self { inboxes: roles.map(|role| (RoleKey::from(role), unbounded())).collect(), actors }
    }

    /// The link of `role`.
    ///
    /// # Panics
    /// If `role` is an actor slot the hub was not made for.
    pub fn link(&self, role: Role) -> LocalLink {
        let inbox = self.inboxes[&RoleKey::from(role)].1.clone();
        let routes = role
            .sends()
            .iter()
            .map(|&channel| {
                let hearers = (0..self.actors)
                    .map(Role::Actor)
                    .chain([Role::Learner, Role::Supervisor])
                    .filter(|hearer| hearer.hears().contains(&channel))
                    .map(|hearer| self.inboxes[&RoleKey::from(hearer)].0.clone())
                    .collect();
                (channel, hearers)
            })
            .collect();
        LocalLink { role, inbox, routes, waiting: None, rejected: Rejected::default() }
    }
}

/// One role's end of a [`LocalHub`].
pub struct LocalLink {
    role: Role,
    inbox: Receiver<Message>,
    routes: HashMap<Channel, Vec<Sender<Message>>>,
    waiting: Option<Message>,
    rejected: Rejected,
}

impl Link for LocalLink {
    fn send(&mut self, message: &Message) -> Result<(), TransportError> {
        let channel = message.kind().channel();
        let hearers =
            self.routes.get(&channel).ok_or(TransportError::NotSender { role: self.role, channel })?;
        for hearer in hearers {
            hearer.send(message.clone()).map_err(|_| TransportError::Disconnected(channel))?;
        }
        Ok(())
    }

    fn receive(&mut self) -> Result<Option<Message>, TransportError> {
        if let Some(message) = self.waiting.take() {
            return Ok(Some(message));
        }
        match self.inbox.try_recv() {
            Ok(message) => Ok(Some(message)),
            // The hub keeps every sender alive, so the inbox never disconnects.
            Err(TryRecvError::Empty | TryRecvError::Disconnected) => Ok(None),
        }
    }

    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        if self.waiting.is_none() {
            match self.inbox.recv_timeout(timeout) {
                Ok(message) => self.waiting = Some(message),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {}
            }
        }
        Ok(())
    }

    fn termination_requested(&self) -> bool {
        false
    }

    fn rejected(&self) -> &Rejected {
        &self.rejected
    }
}

#[cfg(test)]
mod tests {
    use protocol::{Control, LearnerStatus, TransitionBatch};

    use super::*;

    #[test]
    fn messages_reach_exactly_their_hearers() {
        let hub = LocalHub::new(2);
        let (mut learner, mut supervisor) = (hub.link(Role::Learner), hub.link(Role::Supervisor));
        let mut actors = [hub.link(Role::Actor(0)), hub.link(Role::Actor(1))];

        actors[1].send(&Message::Transitions(TransitionBatch::new(1, 2))).unwrap();
        learner.send(&Message::Status(LearnerStatus { updates: 5, ..LearnerStatus::default() })).unwrap();
        supervisor.send(&Message::Control(Control::Stop)).unwrap();

        assert!(matches!(learner.receive().unwrap(), Some(Message::Transitions(b)) if b.actor == 1));
        assert_eq!(learner.receive().unwrap(), Some(Message::Control(Control::Stop)));
        assert_eq!(learner.receive().unwrap(), None);
        for actor in &mut actors {
            assert!(matches!(actor.receive().unwrap(), Some(Message::Status(s)) if s.updates == 5));
            assert_eq!(actor.receive().unwrap(), Some(Message::Control(Control::Stop)));
        }
        assert!(matches!(supervisor.receive().unwrap(), Some(Message::Status(_))));
        assert_eq!(supervisor.receive().unwrap(), None);
    }

    #[test]
    fn a_role_cannot_send_what_is_not_its_own() {
        let hub = LocalHub::new(1);
        let error = hub.link(Role::Actor(0)).send(&Message::Control(Control::Stop)).unwrap_err();
        assert!(matches!(error, TransportError::NotSender { channel: Channel::Control, .. }));
    }

    #[test]
    fn waiting_keeps_what_arrived() {
        let hub = LocalHub::new(1);
        let mut actor = hub.link(Role::Actor(0));
        hub.link(Role::Supervisor).send(&Message::Control(Control::Heartbeat)).unwrap();
        actor.wait(Duration::from_secs(5)).unwrap();
        assert_eq!(actor.receive().unwrap(), Some(Message::Control(Control::Heartbeat)));
        actor.wait(Duration::from_millis(1)).unwrap();
        assert_eq!(actor.receive().unwrap(), None);
    }
}
