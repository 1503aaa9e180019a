"""Parts shared by every algorithm: agent layout, joint env, demonstrations, perception, metrics."""
