"""Study definitions: which runs reproduce which table or figure of the paper."""
